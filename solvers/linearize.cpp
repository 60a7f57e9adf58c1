#include "solvers/linearize.hpp"

#include <algorithm>
#include <cmath>

namespace lpesim::solvers {

namespace {

// The equation that sets unknown u alone: its only nonzero is column u, and no state enters it.
int defining_row(const DaeJacobians& j, int u) {
  for (int i = 0; i < j.Gx.rows(); ++i) {
    if (j.Gx(i, u) == 0.0) continue;
    bool alone = j.Gy.row(i).cwiseAbs().maxCoeff() == 0.0;
    for (int c = 0; c < j.Gx.cols() && alone; ++c) alone = c == u || j.Gx(i, c) == 0.0;
    if (alone) return i;
  }
  return -1;
}

}  // namespace

LinearModel linearize_dae(const DaeJacobians& j, const std::vector<int>& inputs, const std::vector<LinearOutput>& outputs) {
  const int n = static_cast<int>(j.Gx.rows()), ns = static_cast<int>(j.Gy.cols()), nu = static_cast<int>(inputs.size());
  if (j.Gx.cols() != n || j.Gy.rows() != n || static_cast<int>(j.rate_var.size()) != ns)
    throw std::invalid_argument("linearize: Jacobians of inconsistent sizes");
  std::vector<int> row_of_input(nu), keep_row, keep_col, col_pos(n, -1);
  std::vector<uint8_t> is_input(n, 0), dropped(n, 0);
  for (int k = 0; k < nu; ++k) {
    const int u = inputs[k];
    if (u < 0 || u >= n) throw std::invalid_argument("linearize: input unknown " + std::to_string(u) + " out of range");
    row_of_input[k] = defining_row(j, u);
    if (row_of_input[k] < 0)
      throw std::invalid_argument("linearize: unknown " + std::to_string(u) +
                                  " is not an input: no equation sets it alone (it depends on other unknowns or on states)");
    is_input[u] = 1;
    dropped[row_of_input[k]] = 1;
  }
  for (int i = 0; i < n; ++i)
    if (!dropped[i]) keep_row.push_back(i);
  for (int c = 0; c < n; ++c)
    if (!is_input[c]) {
      col_pos[c] = static_cast<int>(keep_col.size());
      keep_col.push_back(c);
    }
  const int nr = static_cast<int>(keep_col.size());
  Eigen::MatrixXd Gr(nr, nr), Gu(nr, nu), Gy(nr, ns);
  for (int a = 0; a < nr; ++a) {
    for (int b = 0; b < nr; ++b) Gr(a, b) = j.Gx(keep_row[a], keep_col[b]);
    for (int k = 0; k < nu; ++k) Gu(a, k) = j.Gx(keep_row[a], inputs[k]);
    Gy.row(a) = j.Gy.row(keep_row[a]);
  }
  // Columns in the unknowns' own scales (dx = S z): a rate of 1e8 Pa/s and a flow of 1 kg/s
  // are then entries of one size, and the LU's rank test compares like with like.
  Eigen::VectorXd sc = Eigen::VectorXd::Ones(nr);
  if (static_cast<int>(j.var_scale.size()) == n)
    for (int b = 0; b < nr; ++b) sc(b) = j.var_scale[keep_col[b]];
  Gr = Gr * sc.asDiagonal();
  Eigen::FullPivLU<Eigen::MatrixXd> lu(Gr);
  if (!lu.isInvertible()) {
    // Name the unknowns the null space moves: what the singular equations leave undetermined.
    const Eigen::MatrixXd ker = lu.kernel();
    std::string which;
    for (int b = 0; b < nr; ++b)
      if (ker.row(b).cwiseAbs().maxCoeff() > 1e-3 * ker.cwiseAbs().maxCoeff())
        which += (which.empty() ? "" : ", ") + std::string("{unknown ") + std::to_string(keep_col[b]) + "}";
    throw std::invalid_argument("linearize: the algebraic equations are singular at this point (rank " +
                                std::to_string(lu.rank()) + " of " + std::to_string(nr) + "); undetermined: " + which);
  }
  const Eigen::MatrixXd Xy = -(sc.asDiagonal() * lu.solve(Gy)), Xu = -(sc.asDiagonal() * lu.solve(Gu));

  // Rates of every state, then the frozen ones out: their row of [A B] vanishes (relative to
  // the largest entry, in the states' own scales).
  Eigen::MatrixXd Af(ns, ns), Bf(ns, nu);
  for (int k = 0; k < ns; ++k) {
    const int r = col_pos[j.rate_var[k]];
    if (r < 0) throw std::invalid_argument("linearize: a state's rate cannot be an input");
    Af.row(k) = Xy.row(r);
    Bf.row(k) = Xu.row(r);
  }
  auto scale = [&](int k) { return k < static_cast<int>(j.state_scale.size()) ? j.state_scale[k] : 1.0; };
  double big = 0;
  for (int k = 0; k < ns; ++k)
    for (int c = 0; c < ns; ++c) big = std::max(big, std::abs(Af(k, c)) * scale(c) / scale(k));
  LinearModel lm;
  for (int k = 0; k < ns; ++k) {
    double row = 0;
    for (int c = 0; c < ns; ++c) row = std::max(row, std::abs(Af(k, c)) * scale(c) / scale(k));
    for (int c = 0; c < nu; ++c) row = std::max(row, std::abs(Bf(k, c)) / scale(k));
    (row <= 1e-12 * std::max(big, 1e-300) ? lm.frozen : lm.states).push_back(k);
  }
  const int nk = static_cast<int>(lm.states.size()), no = static_cast<int>(outputs.size());
  lm.A.resize(nk, nk);
  lm.B.resize(nk, nu);
  lm.C = Eigen::MatrixXd::Zero(no, nk);
  lm.D = Eigen::MatrixXd::Zero(no, nu);
  for (int a = 0; a < nk; ++a) {
    for (int b = 0; b < nk; ++b) lm.A(a, b) = Af(lm.states[a], lm.states[b]);
    lm.B.row(a) = Bf.row(lm.states[a]);
  }
  for (int o = 0; o < no; ++o) {
    const LinearOutput& out = outputs[o];
    if (out.state >= 0) {
      auto it = std::find(lm.states.begin(), lm.states.end(), out.state);
      if (it != lm.states.end()) lm.C(o, it - lm.states.begin()) = 1.0;  // a frozen state: constant
    } else if (out.var >= 0 && out.var < n) {
      if (is_input[out.var]) {
        for (int k = 0; k < nu; ++k) lm.D(o, k) = inputs[k] == out.var ? 1.0 : 0.0;
      } else {
        const int r = col_pos[out.var];
        for (int b = 0; b < nk; ++b) lm.C(o, b) = Xy(r, lm.states[b]);
        lm.D.row(o) = Xu.row(r);
      }
    } else {
      throw std::invalid_argument("linearize: output " + std::to_string(o) + " names no unknown or state");
    }
  }
  if (nk > 0) {
    Eigen::EigenSolver<Eigen::MatrixXd> es(lm.A, false);
    for (int i = 0; i < nk; ++i) lm.poles.push_back(es.eigenvalues()(i));
    std::sort(lm.poles.begin(), lm.poles.end(), [](auto a, auto b) { return a.real() > b.real(); });
    Eigen::FullPivLU<Eigen::MatrixXd> la(lm.A);
    if (la.isInvertible()) lm.dc_gain = lm.D - lm.C * la.solve(lm.B);
  } else {
    lm.dc_gain = lm.D;
  }
  return lm;
}

}  // namespace lpesim::solvers
