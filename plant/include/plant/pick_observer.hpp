#pragma once
/// \file Watching a plug model's decisions: every decided cell as a PickRecord (what the
/// machine did, the seedling, the outcome), in call order. `cycletest --picks` writes them.
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "plant/plug_model.hpp"
#include "plant/seedlings.hpp"

namespace rowfeed::plant {

struct PickRecord {
  PickConditions conditions;
  Seedling seedling;
  PickOutcome outcome;
};

using PickObserver = std::function<void(const PickRecord&)>;

/// A PlugModel that decides through another and reports every decided cell, in call order.
class ObservedPlugModel : public PlugModel {
 public:
  ObservedPlugModel(std::unique_ptr<PlugModel> inner, PickObserver observer)
      : inner_(std::move(inner)), observer_(std::move(observer)) {}
  std::string name() const override { return inner_->name(); }
  PickOutcome pick(const PickConditions& c, const Seedling& s) override {
    PickRecord r{c, s, inner_->pick(c, s)};
    observer_(r);
    return r.outcome;
  }
  std::vector<PickOutcome> pick_row(std::span<const PickConditions> c, std::span<const Seedling> s) override {
    auto out = inner_->pick_row(c, s);
    for (std::size_t k = 0; k < out.size(); ++k) observer_(PickRecord{c[k], s[k], out[k]});
    return out;
  }

 private:
  std::unique_ptr<PlugModel> inner_;
  PickObserver observer_;
};

}  // namespace rowfeed::plant
