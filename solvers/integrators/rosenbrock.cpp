#include "solvers/integrators/rosenbrock.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace lpesim::solvers {

bool difference_jacobian(const StageRhs& f, int stage, int n, double t, const double* y, const double* f0,
                         const double* typical, double rel, double time_scale, std::vector<double>& J,
                         std::vector<double>& T, std::vector<double>& work, int* evaluations,
                         const std::vector<int>* columns) {
  J.assign(static_cast<size_t>(n) * n, 0.0);
  T.assign(n, 0.0);
  work.resize(2 * static_cast<size_t>(n));
  double* yp = work.data();
  double* fp = work.data() + n;
  int evals = 0;
  std::copy(y, y + n, yp);
  const int nc = columns ? static_cast<int>(columns->size()) : n;
  for (int c = 0; c < nc; ++c) {
    const int j = columns ? (*columns)[c] : c;
    const double d = rel * std::max(std::fabs(y[j]), typical[j]);
    // Forward, else backward (a state on the edge of what the right-hand side accepts).
    yp[j] = y[j] + d;
    ++evals;
    bool ok = f(stage, t, yp, fp);
    if (!ok) {
      yp[j] = y[j] - d;
      ++evals;
      ok = f(stage, t, yp, fp);
    }
    const double dj = yp[j] - y[j];  // the step as represented
    if (!ok) {
      if (evaluations) *evaluations = evals;
      return false;
    }
    for (int i = 0; i < n; ++i) J[static_cast<size_t>(i) * n + j] = (fp[i] - f0[i]) / dj;
    yp[j] = y[j];
  }
  const double dt = rel * std::max(std::fabs(t), time_scale);
  ++evals;
  if (!f(stage, t + dt, y, fp)) {
    if (evaluations) *evaluations = evals;
    return false;
  }
  const double dtr = (t + dt) - t;
  for (int i = 0; i < n; ++i) T[i] = (fp[i] - f0[i]) / dtr;
  if (evaluations) *evaluations = evals;
  return true;
}

int rosenbrock23_step(const StageRhs& f, int n, double t, double h, const double* y, const std::vector<double>& J,
                      const std::vector<double>& T, std::vector<std::vector<double>>& k, double* y_new, double* err,
                      std::vector<double>& work, const std::vector<int>* columns) {
  static const double d = 1.0 / (2.0 + std::sqrt(2.0)), e32 = 6.0 + std::sqrt(2.0);
  k.resize(3);
  for (auto& ki : k) ki.resize(n);
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using Vec = Eigen::VectorXd;
  const double hd = h * d;
  // W = I - h d J. With J nonzero in the columns C only, W z = b is, C first, the block
  // triangular [[I - h d J_CC, 0], [-h d J_NC, I]]: (I - h d J_CC) z_C = b_C, then
  // z_i = b_i + h d sum_c J_ic z_c for the rest (and W is singular iff I - h d J_CC is).
  std::vector<int> all;
  if (!columns) {
    all.resize(n);
    for (int j = 0; j < n; ++j) all[j] = j;
  }
  const std::vector<int>& C = columns ? *columns : all;
  const int m = static_cast<int>(C.size());
  Mat A(m, m);
  double jmax = 0.0;
  for (double v : J) jmax = std::max(jmax, std::fabs(v));
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) A(a, b) = (a == b ? 1.0 : 0.0) - hd * J[static_cast<size_t>(C[a]) * n + C[b]];
  Eigen::PartialPivLU<Mat> lu(A);
  // PartialPivLU does not report singularity: a pivot at roundoff level of W's terms, 1 (the
  // identity) and h d |J|, or not finite, is checked here.
  const auto& U = lu.matrixLU();
  const double wscale = 1.0 + hd * jmax;
  for (int i = 0; i < m; ++i)
    if (!(std::fabs(U(i, i)) > 1e-14 * wscale) || !std::isfinite(U(i, i))) return -2;
  Vec bC(m);
  auto solve = [&](const Vec& b) {
    for (int a = 0; a < m; ++a) bC[a] = b[C[a]];
    const Vec zC = lu.solve(bC);
    Vec z = b;
    if (m < n)
      for (int i = 0; i < n; ++i) {
        const double* Ji = J.data() + static_cast<size_t>(i) * n;
        for (int a = 0; a < m; ++a) z[i] += hd * Ji[C[a]] * zC[a];
      }
    for (int a = 0; a < m; ++a) z[C[a]] = zC[a];
    return z;
  };
  const Eigen::Map<const Vec> F0(k[0].data(), n), Tv(T.data(), n);
  const Vec k1 = solve(F0 + hd * Tv);
  work.resize(n);
  for (int q = 0; q < n; ++q) work[q] = y[q] + 0.5 * h * k1[q];
  if (!f(1, t + 0.5 * h, work.data(), k[1].data())) return 1;
  const Eigen::Map<const Vec> F1(k[1].data(), n);
  const Vec k2 = solve(F1 - k1) + k1;
  for (int q = 0; q < n; ++q) y_new[q] = y[q] + h * k2[q];
  if (!f(2, t + h, y_new, k[2].data())) return 2;
  const Eigen::Map<const Vec> F2(k[2].data(), n);
  const Vec k3 = solve(F2 - e32 * (k2 - F1) - 2.0 * (k1 - F0) + hd * Tv);
  for (int q = 0; q < n; ++q) err[q] = h / 6.0 * (k1[q] - 2.0 * k2[q] + k3[q]);
  return -1;
}

}  // namespace lpesim::solvers
