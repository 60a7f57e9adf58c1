#pragma once
// Embedded explicit Runge-Kutta pairs and what an adaptive time loop needs around them: the
// Butcher tableau, one step with its error estimate, the weighted RMS error norm, the step-size
// controller, a cubic Hermite dense output and root finding on it (Illinois). Generic numerics:
// the right-hand side is a callback over arrays, so an engine, a DAE's algebraic solve at every
// stage, or a test ODE all look the same from here.
//
//   Bogacki-Shampine 3(2) (Bogacki & Shampine 1989): 4 stages, FSAL (the last stage is the
//     first of the next step), so 3 new evaluations per accepted step; the 3rd-order solution is
//     propagated (local extrapolation), the embedded 2nd-order one only estimates the error.
//   Dormand-Prince 5(4) (Dormand & Prince 1980): 7 stages, FSAL, 6 new evaluations per step.
#include <functional>
#include <string>
#include <vector>

namespace lpesim::solvers {

struct ButcherTableau {
  std::string name;
  int stages = 0;
  int order = 0;           // of the propagated solution
  int embedded_order = 0;  // of the error estimator: the controller's exponent is 1/(embedded_order+1)
  bool fsal = false;       // the last stage is evaluated at (t + h, y_new): the next step's first
  // Where the propagated method's stability region crosses the negative real axis (|h lambda|):
  // about 2.51 for BS32's 3rd-order, 3.31 for DP54's 5th-order solution.
  double real_stability = 0;
  // Linearly implicit (rosenbrock.hpp's ros23): the step is rosenbrock23_step, with J and T,
  // not rk_step; a, b, e are empty and real_stability is infinite (L-stable).
  bool linearly_implicit = false;
  std::vector<double> c, b, e;  // nodes, weights, e = b - b_hat (the error estimate's weights)
  std::vector<double> a;        // row-major stages x stages, strictly lower triangular
  double A(int i, int j) const { return a[static_cast<size_t>(i) * stages + j]; }
};

const ButcherTableau& bogacki_shampine_32();
const ButcherTableau& dormand_prince_54();
const ButcherTableau& rosenbrock_23();  // ode23s's pair: stages 3 (F0, F1 at h/2, F2 at h: FSAL)
// "bs32", "dp54" or "ros23"; nullptr for any other name.
const ButcherTableau* find_tableau(const std::string& name);

// f(i, t, y, dydt): the right-hand side at stage i of the step (i = 0 the step's start); false
// if it cannot be evaluated there (an algebraic solve failed): the step is then rejected.
using StageRhs = std::function<bool(int stage, double t, const double* y, double* dydt)>;

// One step of size h from (t, y) with k[0] = f(t, y) given (FSAL or evaluated by the caller).
// k holds tab.stages arrays of n; y_new the propagated solution; err = h * sum e_i k_i.
// For an FSAL pair the last stage is f(t + h, y_new). Returns the failing stage's index, or -1.
int rk_step(const ButcherTableau& tab, const StageRhs& f, int n, double t, double h, const double* y,
            std::vector<std::vector<double>>& k, double* y_new, double* err, std::vector<double>& work);

// sqrt(mean_i (err_i / (atol_i + rtol * max(|y0_i|, |y1_i|)))^2): a step is accepted at <= 1.
double error_norm(int n, const double* err, const double* y0, const double* y1, const double* atol, double rtol);

// A step's estimate of the right-hand side's Lipschitz constant (its stiffness): the weighted
// RMS of f(t1, y1) - f(t0, y0) over that of y1 - y0, weights atol_i + rtol |y_i|; 0 where the
// states did not move. h times it beyond the pair's real_stability means the step lies outside
// the stability region, where an embedded error estimate can be fooled for a step or two.
double stiffness_estimate(int n, const double* f0, const double* f1, const double* y0, const double* y1,
                          const double* atol, double rtol);

// The standard controller (Hairer, Norsett & Wanner I, II.4): h_new = h * clamp(safety *
// norm^(-1/(q+1)), fac_min, fac_max), q the embedded order; after a rejection the step may not
// grow (fac_max = 1) until a step is accepted.
struct StepController {
  double safety = 0.9, fac_min = 0.2, fac_max = 5.0;
  double factor(double norm, int embedded_order, bool after_reject) const;
};

// Cubic Hermite interpolation on a step [t0, t0 + h] from y and y' at both ends (3rd order,
// that of BS32's solution; for DP54 it is below the pair's order and serves output only).
// theta in [0, 1]; writes n values.
void hermite(int n, double theta, double h, const double* y0, const double* f0, const double* y1, const double* f1,
             double* out);

// The earliest root of g on [0, 1] with g(0) > 0 >= g(1), by the Illinois variant of regula
// falsi: returns a theta with g(theta) <= 0 within tol of the crossing (the right end of the last
// bracket, so the mode change it triggers is already due there). iterations: evaluations used.
double illinois_root(const std::function<double(double)>& g, double g0, double g1, double tol, int max_iter = 60,
                     int* iterations = nullptr);

}  // namespace lpesim::solvers
