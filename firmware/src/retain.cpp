#include "firmware/retain.hpp"

#include <cerrno>
#include <cstdlib>
#include <limits>

namespace rowfeed::firmware {

namespace {

const char* type_name(std::size_t index) {
  static const char* names[] = {"int", "bool", "text"};
  return names[index];
}

std::string escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == '\\')
      out += "\\\\";
    else if (c == '\n')
      out += "\\n";
    else
      out += c;
  }
  return out;
}

// Throws RetainError on a dangling or unknown escape.
std::string unescape(const std::string& s, const std::string& name) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '\\') {
      out += s[i];
      continue;
    }
    if (++i == s.size()) throw RetainError("retained " + name + ": text ends in an escape");
    if (s[i] == '\\')
      out += '\\';
    else if (s[i] == 'n')
      out += '\n';
    else
      throw RetainError("retained " + name + ": unknown escape \\" + std::string(1, s[i]));
  }
  return out;
}

struct Line {
  std::string name, value;
};

std::vector<Line> split(const std::string& image) {
  std::vector<Line> lines;
  std::size_t at = 0;
  while (at < image.size()) {
    const std::size_t end = image.find('\n', at);
    if (end == std::string::npos) throw RetainError("retained image: the last line is not complete");
    const std::string line = image.substr(at, end - at);
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos) throw RetainError("retained image: line '" + line + "' has no '='");
    lines.push_back({line.substr(0, eq), line.substr(eq + 1)});
    at = end + 1;
  }
  return lines;
}

}  // namespace

void RetainArea::declare(std::string name, int& v) { declare(std::move(name), Ref{&v}); }
void RetainArea::declare(std::string name, bool& v) { declare(std::move(name), Ref{&v}); }
void RetainArea::declare(std::string name, std::string& v) { declare(std::move(name), Ref{&v}); }

void RetainArea::declare(std::string name, Ref ref) {
  if (name.empty() || name.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.") !=
                          std::string::npos)
    throw std::logic_error("retained variable name '" + name + "': use letters, digits, '_' and '.'");
  for (const Var& v : vars_)
    if (v.name == name) throw std::logic_error("retained variable '" + name + "' declared twice");
  const Value now = read(ref);
  vars_.push_back({std::move(name), ref, now, now});
}

RetainArea::Value RetainArea::read(const Ref& r) {
  return std::visit([](auto* p) { return Value{*p}; }, r);
}

void RetainArea::write(const Ref& r, const Value& v) {
  std::visit([&v](auto* p) { *p = std::get<std::remove_reference_t<decltype(*p)>>(v); }, r);
}

std::string RetainArea::layout() const {
  std::string s;
  for (const Var& v : vars_) s += v.name + ":" + type_name(v.ref.index()) + ";";
  return s;
}

std::string RetainArea::image() const {
  std::string s;
  for (const Var& v : vars_) {
    s += v.name + "=";
    const Value x = read(v.ref);
    if (const int* i = std::get_if<int>(&x))
      s += std::to_string(*i);
    else if (const bool* b = std::get_if<bool>(&x))
      s += *b ? "1" : "0";
    else
      s += escape(std::get<std::string>(x));
    s += "\n";
  }
  return s;
}

void RetainArea::restore(const std::string& image) {
  const std::vector<Line> lines = split(image);
  std::vector<Value> values;
  for (std::size_t k = 0; k < vars_.size(); ++k) {
    const Var& v = vars_[k];
    if (k >= lines.size()) throw RetainError("retained image: no value for " + v.name);
    if (lines[k].name != v.name)
      throw RetainError("retained image: line " + std::to_string(k + 1) + " holds '" + lines[k].name +
                        "' where this program retains '" + v.name + "'");
    const std::string& text = lines[k].value;
    switch (v.ref.index()) {
      case 0: {
        char* end = nullptr;
        errno = 0;
        const long n = std::strtol(text.c_str(), &end, 10);
        if (text.empty() || *end != '\0' || errno == ERANGE || n < std::numeric_limits<int>::min() ||
            n > std::numeric_limits<int>::max())
          throw RetainError("retained " + v.name + ": '" + text + "' is not an int");
        values.emplace_back(static_cast<int>(n));
        break;
      }
      case 1:
        if (text != "0" && text != "1") throw RetainError("retained " + v.name + ": '" + text + "' is not 0 or 1");
        values.emplace_back(text == "1");
        break;
      default:
        values.emplace_back(unescape(text, v.name));
    }
  }
  if (lines.size() > vars_.size())
    throw RetainError("retained image: '" + lines[vars_.size()].name + "' is not retained by this program");
  for (std::size_t k = 0; k < vars_.size(); ++k) {
    write(vars_[k].ref, values[k]);
    vars_[k].committed = values[k];
  }
}

void RetainArea::clear() {
  for (Var& v : vars_) {
    write(v.ref, v.initial);
    v.committed = v.initial;
  }
}

bool RetainArea::changed() const {
  // Called every scan: compares in place (no copy of a text).
  for (const Var& v : vars_) {
    const bool same = std::visit(
        [&v](auto* p) {
          using T = std::remove_reference_t<decltype(*p)>;
          return *p == std::get<T>(v.committed);
        },
        v.ref);
    if (!same) return true;
  }
  return false;
}

void RetainArea::mark_committed() {
  for (Var& v : vars_) v.committed = read(v.ref);
}

std::string RetainArea::value_in(const std::string& image, const std::string& name) {
  for (const Line& l : split(image))
    if (l.name == name) return unescape(l.value, name);
  throw RetainError("retained image: no value for " + name);
}

}  // namespace rowfeed::firmware
