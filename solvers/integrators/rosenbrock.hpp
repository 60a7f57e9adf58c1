#pragma once
// A linearly implicit (Rosenbrock) pair for stiff right-hand sides, in the same shape as the
// explicit pairs of embedded_rk.hpp: the same StageRhs callback, k[0] = f(t, y) given, the last
// stage f(t + h, y_new) (FSAL), an error estimate err, so that an adaptive loop, its controller,
// its Hermite dense output and its event location take it unchanged.
//
//   ros23: the modified Rosenbrock 2(3) pair of MATLAB's ode23s (Shampine & Reichelt, "The
//     MATLAB ODE Suite", SIAM J. Sci. Comput. 18, 1997, section 3.1): with d = 1/(2 + sqrt 2),
//     W = I - h d J,
//       k1 = W^-1 (F0 + h d T)
//       F1 = f(t + h/2, y + h/2 k1);  k2 = W^-1 (F1 - k1) + k1
//       y_new = y + h k2;             F2 = f(t + h, y_new)
//       k3 = W^-1 (F2 - e32 (k2 - F1) - 2 (k1 - F0) + h d T),  e32 = 6 + sqrt 2
//       err = h/6 (k1 - 2 k2 + k3)
//     second order, L-stable, so its steps are limited by accuracy, not by the fastest poles;
//     J = df/dy and T = df/dt (estimated by differences here: the pair is used with an
//     approximate J, as ode23s is with numerical Jacobians). 2 new evaluations per step besides J.
#include <vector>

#include "solvers/integrators/embedded_rk.hpp"

namespace lpesim::solvers {

// J (n x n, row-major: J[i * n + j] = df_i/dy_j) and T (n) by forward differences of f at
// stage index `stage` (a caller's marker for "a Jacobian evaluation"), from f0 = f(t, y):
// column j from y + d_j e_j with d_j = rel * max(|y_j|, typical_j), and T from t + dt_T with
// dt_T = rel * max(|t|, time_scale). False if an evaluation fails. evaluations: how many.
// columns (optional): the only states f can depend on (the others' columns are zero and are not
// evaluated), e.g. the states a system's structure shows in its equations.
bool difference_jacobian(const StageRhs& f, int stage, int n, double t, const double* y, const double* f0,
                         const double* typical, double rel, double time_scale, std::vector<double>& J,
                         std::vector<double>& T, std::vector<double>& work, int* evaluations = nullptr,
                         const std::vector<int>* columns = nullptr);

// One ros23 step of size h from (t, y) with k[0] = f(t, y) and J, T at (t, y). k is resized to 3
// (k[1] = F1, k[2] = F2 = f(t + h, y_new)). Returns the failing stage's index, -2 if W is
// singular, or -1. columns (optional): J's only nonzero columns (difference_jacobian's), so
// that W's solves reduce to those columns' block (the engine's: 5 of 23).
int rosenbrock23_step(const StageRhs& f, int n, double t, double h, const double* y, const std::vector<double>& J,
                      const std::vector<double>& T, std::vector<std::vector<double>>& k, double* y_new, double* err,
                      std::vector<double>& work, const std::vector<int>* columns = nullptr);

}  // namespace lpesim::solvers
