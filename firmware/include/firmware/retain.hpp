#pragma once
/// \file IEC 61131-3 `VAR RETAIN`: the variables a program declares retained keep their values
/// across a warm restart and go back to their initial values on a cold one.
///
/// The program declares each variable once (name and reference, in its constructor); the
/// area reads and writes them through the references. Keeping the image is the composition's
/// business (rig/production.hpp commits it with the production log at the end of a scan in
/// which it changed); firmware/ sees no file and no clock.
///
/// The image is text, one `name=value` line per variable in declaration order; integers in
/// decimal, text with `\\` and `\n` escaped. Two images are compatible only when their
/// layouts (names and types, in order) are equal: a retained file written by a program with
/// other variables is refused, never read in part.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace rowfeed::firmware {

/// A retained image that does not fit the declared variables.
class RetainError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RetainArea {
 public:
  RetainArea() = default;
  RetainArea(const RetainArea&) = delete;
  RetainArea& operator=(const RetainArea&) = delete;

  /// Declare a retained variable; its present value is the one a cold start restores.
  /// Names are unique, made of [A-Za-z0-9_.]; throws std::logic_error otherwise.
  void declare(std::string name, int& v);
  void declare(std::string name, bool& v);
  void declare(std::string name, std::string& v);

  /// "name:type;…" in declaration order (type int, bool or text).
  std::string layout() const;
  /// The variables' present values as an image.
  std::string image() const;
  /// Warm start: every variable from `image`. Throws RetainError naming the first variable
  /// missing, extra, out of order or unreadable; then no variable has changed.
  void restore(const std::string& image);
  /// Cold start: every variable to its declared initial value.
  void clear();
  /// A variable differs from the image last committed (mark_committed), restored or cleared.
  bool changed() const;
  void mark_committed();

  /// The value of `name` in `image` as text (unescaped), without restoring it: what a
  /// composition needs before the program exists (the recipe in force). Throws RetainError.
  static std::string value_in(const std::string& image, const std::string& name);

 private:
  using Ref = std::variant<int*, bool*, std::string*>;
  using Value = std::variant<int, bool, std::string>;
  struct Var {
    std::string name;
    Ref ref;
    Value initial, committed;
  };
  void declare(std::string name, Ref ref);
  static Value read(const Ref& r);
  static void write(const Ref& r, const Value& v);
  std::vector<Var> vars_;
};

}  // namespace rowfeed::firmware
