#pragma once
/// \file Nearest names, for "did you mean" in error messages.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace rowfeed {

/// Levenshtein distance, ignoring ASCII case.
std::size_t edit_distance(std::string_view a, std::string_view b);

/// Up to `n` of `candidates` closest to `name`, best first: a candidate that starts with
/// `name` (ignoring case) ranks first, then by edit distance; candidates further than
/// max(3, name.size() / 2) edits are left out. Ties keep the candidates' order.
std::vector<std::string> nearest_names(std::string_view name, const std::vector<std::string>& candidates,
                                       std::size_t n = 3);

}  // namespace rowfeed
