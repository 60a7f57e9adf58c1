#pragma once
// The paper's offline combustion table (Eq. 23 text): T, c*, k, R of the products as functions
// of chamber pressure and O/F, read by bilinear interpolation. Outside the grid the nearest
// edge value is used (documented clamp), so start-up states at 1 atm or extreme O/F are defined.
#include <string>
#include <vector>

#include "model/scalar.hpp"

namespace lpesim::model {

struct GasProperties {
  double T_K, cstar_m_s, gamma, R_J_kgK;
};

class CombustionTable {
 public:
  // Reads the CSV (columns p_Pa,of,T_K,cstar_m_s,gamma_s,R_J_kgK[,M]); '#' lines are comments.
  // Throws std::runtime_error naming the file and line on a malformed or non-rectangular table.
  static CombustionTable load(const std::string& path);

  const std::vector<double>& pressures() const { return p_; }
  const std::vector<double>& mixture_ratios() const { return of_; }

  // Interpolates column c (0 T, 1 c*, 2 gamma, 3 R) at (p, of).
  template <class T>
  T lookup(int c, const T& p, const T& of) const {
    int i; int j; double wp; double wo;
    pg_.locate(value_of(p), i, wp);
    og_.locate(value_of(of), j, wo);
    const double* v = val_.data();
    auto at = [&](int ii, int jj) { return v[4 * (ii * nof() + jj) + c]; };
    // Weights are affine in p and of inside a cell, so the Jet carries the cell's slopes.
    T tp = clamped_weight(p, i, p_, wp);
    T to = clamped_weight(of, j, of_, wo);
    T a0 = at(i, j) + (at(i, j + 1) - at(i, j)) * to;
    T a1 = at(i + 1, j) + (at(i + 1, j + 1) - at(i + 1, j)) * to;
    return a0 + (a1 - a0) * tp;
  }
  // Every column at once, one cell search: out[c] is bit for bit lookup(c, p, of).
  void lookup_all(double p, double of, double out[4]) const {
    int i; int j; double wp; double wo;
    pg_.locate(p, i, wp);
    og_.locate(of, j, wo);
    const double* v00 = val_.data() + 4 * (i * nof() + j);
    const double* v10 = v00 + 4 * nof();
    const double tp = clamped_weight(p, i, p_, wp), to = clamped_weight(of, j, of_, wo);
    for (int c = 0; c < 4; ++c) {
      const double a0 = v00[c] + (v00[c + 4] - v00[c]) * to;
      const double a1 = v10[c] + (v10[c + 4] - v10[c]) * to;
      out[c] = a0 + (a1 - a0) * tp;
    }
  }
  GasProperties at(double p, double of) const {
    return {lookup(0, p, of), lookup(1, p, of), lookup(2, p, of), lookup(3, p, of)};
  }

 private:
  int nof() const { return static_cast<int>(of_.size()); }
  // Cell of x in grid g: an index table over uniform bins gives the cell in O(1).
  struct Grid {
    std::vector<double> g;
    std::vector<int> bin_cell;
    double x0 = 0, inv_bin = 0;
    void index();
    // Inline: every table residual locates (p, O/F), several times per time step.
    void locate(double x, int& i, double& w) const {
      const int n = static_cast<int>(g.size());
      if (x <= g.front()) { i = 0; w = 0.0; return; }
      if (x >= g.back()) { i = n - 2; w = 1.0; return; }
      i = bin_cell[static_cast<int>((x - x0) * inv_bin)];
      while (i + 2 < n && g[i + 1] <= x) ++i;  // a bin can straddle one grid line
      w = (x - g[i]) / (g[i + 1] - g[i]);
    }
  };
  // Inside the grid the weight is (x - g_i)/(g_{i+1} - g_i), a grid line included (the slope
  // is then the cell's above it); outside the grid it is frozen at 0 or 1.
  template <class T>
  static T clamped_weight(const T& x, int i, const std::vector<double>& g, double w) {
    const double v = value_of(x);
    if (v < g.front() || v >= g.back()) return T(w);
    return (x - g[i]) / (g[i + 1] - g[i]);
  }
  std::vector<double> p_, of_, val_;  // val_: [ip][iof][4]
  Grid pg_, og_;
};

}  // namespace lpesim::model
