#include "model/engine_spec.hpp"

#include <algorithm>

namespace lpesim::model {

double Schedule::at(double t) const {
  if (points.empty()) return 0.0;
  if (t <= points.front().first) return points.front().second;
  for (size_t i = 1; i < points.size(); ++i) {
    auto [t1, v1] = points[i];
    if (t < t1) {
      auto [t0, v0] = points[i - 1];
      return t1 > t0 ? v0 + (v1 - v0) * (t - t0) / (t1 - t0) : v1;
    }
  }
  return points.back().second;
}

std::vector<double> Schedule::kinks() const {
  std::vector<double> k;
  for (auto& p : points) k.push_back(p.first);
  return k;
}

// Starter profile: linear rise, constant burn, linear tail-off (a solid grain's typical trace).
double StarterSpec::flow_at(double t) const {
  double s = t - ignition_s;
  if (s <= 0) return 0.0;
  if (s < rise_s) return flow_kg_s * s / rise_s;
  if (s < rise_s + burn_s) return flow_kg_s;
  double r = s - rise_s - burn_s;
  if (r < tailoff_s) return flow_kg_s * (1.0 - r / tailoff_s);
  return 0.0;
}

std::vector<double> StarterSpec::kinks() const {
  return {ignition_s, ignition_s + rise_s, ignition_s + rise_s + burn_s, ignition_s + rise_s + burn_s + tailoff_s};
}

}  // namespace lpesim::model
