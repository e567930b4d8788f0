#include "plant/plug_model.hpp"

#include <stdexcept>

namespace rowfeed::plant {

std::vector<PickOutcome> PlugModel::pick_row(std::span<const PickConditions> conditions,
                                             std::span<const Seedling> seedlings) {
  if (conditions.size() != seedlings.size())
    throw std::invalid_argument("pick_row: conditions and seedlings differ in length");
  std::vector<PickOutcome> out;
  out.reserve(conditions.size());
  for (std::size_t i = 0; i < conditions.size(); ++i) out.push_back(pick(conditions[i], seedlings[i]));
  return out;
}

}  // namespace rowfeed::plant
