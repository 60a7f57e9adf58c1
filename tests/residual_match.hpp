#pragma once
// The prepared ops (EngineModel::residuals, residual(i), and a RowSet's residual_set) against
// the templated residual<double> (reference_residual): how many equations differ in any bit.
#include <cstring>
#include <string>
#include <vector>

#include "model/engine_model.hpp"

namespace lpesim::testing {

// Number of equations whose prepared residual differs in any bit from the reference.
inline int mismatches(const model::EngineModel& m, const std::vector<double>& y, const std::vector<double>& x,
                      const model::Mode& mode, double t, std::string* first) {
  std::vector<double> delayed(m.delay_sources().size(), 0.0), r(m.n_unknowns());
  for (size_t k = 0; k < delayed.size(); ++k) delayed[k] = x[m.delay_sources()[k].var];
  model::Context c{&mode, t, delayed.data()};
  m.residuals(x.data(), y.data(), c, r.data());
  int bad = 0;
  for (int i = 0; i < m.n_unknowns(); ++i) {
    const double ref = m.reference_residual(i, x.data(), y.data(), c), one = m.residual(i, x.data(), y.data(), c);
    if (std::memcmp(&ref, &r[i], sizeof ref) != 0 || std::memcmp(&ref, &one, sizeof ref) != 0) {
      if (!bad && first) *first = m.equation_names()[i] + ": " + std::to_string(r[i]) + " vs " + std::to_string(ref);
      ++bad;
    }
  }
  // Row sets (nested's final check): every row in reverse order, and every third row, so that a
  // chamber's table lookups are split across sets and sorted by kind within one.
  std::vector<int> reverse, third;
  for (int i = m.n_unknowns() - 1; i >= 0; --i) reverse.push_back(i);
  for (int i = 1; i < m.n_unknowns(); i += 3) third.push_back(i);
  for (const std::vector<int>* rows : {&reverse, &third}) {
    const int n = static_cast<int>(rows->size());
    std::vector<double> rs(n, -1.0);
    m.residual_set(m.prepare_rows(rows->data(), n), x.data(), y.data(), c, rs.data());
    for (int k = 0; k < n; ++k) {
      const int i = (*rows)[k];
      const double ref = m.reference_residual(i, x.data(), y.data(), c);
      if (std::memcmp(&ref, &rs[k], sizeof ref) != 0) {
        if (!bad && first) *first = "row set: " + m.equation_names()[i] + ": " + std::to_string(rs[k]) + " vs " + std::to_string(ref);
        ++bad;
      }
    }
  }
  return bad;
}

}  // namespace lpesim::testing
