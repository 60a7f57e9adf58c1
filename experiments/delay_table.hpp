#pragma once
// The paper's table of delayed values: the history of each delayed quantity, read at t - tau
// by linear interpolation (before the start: the first recorded value).
#include <vector>

#include "model/engine_model.hpp"

namespace lpesim::experiments {

class DelayTable {
 public:
  explicit DelayTable(std::vector<model::DelaySource> src) : src_(std::move(src)), hist_(src_.size()), out_(src_.size(), 0.0) {}
  void record(double t, const double* x) {
    for (size_t i = 0; i < src_.size(); ++i)
      if (src_[i].tau > 0) hist_[i].push_back({t, x[src_[i].var]});
  }
  // Values at t - tau of every source, in the model's delay-slot order.
  const double* values_at(double t) {
    cursor_.resize(src_.size(), 0);
    for (size_t i = 0; i < src_.size(); ++i) {
      if (src_[i].tau <= 0) continue;  // the model reads the present value itself
      const auto& h = hist_[i];
      double tq = t - src_[i].tau;
      if (h.empty()) { out_[i] = 0.0; continue; }
      size_t& c = cursor_[i];
      while (c + 1 < h.size() && h[c + 1].first <= tq) ++c;
      if (tq <= h.front().first) { out_[i] = h.front().second; continue; }
      if (c + 1 >= h.size()) { out_[i] = h.back().second; continue; }
      double w = (tq - h[c].first) / (h[c + 1].first - h[c].first);
      out_[i] = h[c].second + w * (h[c + 1].second - h[c].second);
    }
    return out_.data();
  }

 private:
  std::vector<model::DelaySource> src_;
  std::vector<std::vector<std::pair<double, double>>> hist_;
  std::vector<size_t> cursor_;
  std::vector<double> out_;
};

}  // namespace lpesim::experiments
