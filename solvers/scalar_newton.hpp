#pragma once
// Safeguarded single-variable Newton-Raphson: the building block of the nested back end.
// f(x) is driven to |f| <= tol inside [lo, hi]. The derivative is a forward difference
// (Newton-Raphson as the paper's FORTRAN would do it) or, optionally, the secant through the
// last two iterates. Once a sign change is seen the root is bracketed, and a step that leaves
// the bracket, or that follows a step which did not halve |f|, is replaced by bisection, so
// the iteration cannot run away or stall (the safeguard of Numerical Recipes' rtsafe).
#include <cmath>
#include <limits>

#include "solvers/report.hpp"

namespace lpesim::solvers {

struct ScalarNewtonOptions {
  double tol = 1e-10;          // on |f| (f is a scaled residual)
  int max_iterations = 60;
  double fd_relative_step = 1e-7;
  bool secant = false;         // derivative from the last two iterates after the first
};

// A derivative carried from one solve to the next (the previous time step's slope): used for
// the first step only; later steps take a fresh forward difference (or the secant), which
// is remembered for the next solve.
struct SlopeMemory {
  double slope = 0.0;
  bool valid = false;
};

struct ScalarResult {
  double x = 0, f = 0;
  int iterations = 0, evaluations = 0;
  bool converged = false;
  const char* reason = "";
  Termination termination = Termination::NoConvergence;  // why it stopped, if not converged
};

// x_scale sets the finite-difference step where x is near zero.
template <class F>
ScalarResult solve_scalar(F&& f, double x0, double lo, double hi, double x_scale, const ScalarNewtonOptions& o,
                          SlopeMemory* memory = nullptr) {
  ScalarResult r;
  double x = x0 < lo ? lo : (x0 > hi ? hi : x0);
  double fx = f(x);
  r.evaluations = 1;
  double neg = std::numeric_limits<double>::quiet_NaN(), pos = neg;  // bracket ends
  double x_prev = neg, f_prev = neg;
  while (true) {
    if (!std::isfinite(fx)) { r.reason = "residual is not finite"; r.termination = Termination::InvalidValue; break; }
    if (std::abs(fx) <= o.tol) { r.converged = true; r.reason = "converged"; r.termination = Termination::Converged; break; }
    if (r.iterations >= o.max_iterations) { r.reason = "iteration limit"; r.termination = Termination::MaxIterations; break; }
    ++r.iterations;
    (fx < 0 ? neg : pos) = x;
    const bool bracketed = !std::isnan(neg) && !std::isnan(pos);
    double d;
    // The carried slope serves while it converges fast (|f| down 10x per step): a chord
    // iteration; otherwise a fresh derivative is taken.
    const bool reuse = memory && memory->valid && r.iterations == 1;
    if (reuse) {
      d = memory->slope;
    } else if (o.secant && std::isfinite(x_prev) && x_prev != x) {
      d = (fx - f_prev) / (x - x_prev);
    } else {
      double h = o.fd_relative_step * std::max(std::abs(x), x_scale);
      if (x + h > hi) h = -h;
      double f2 = f(x + h);
      ++r.evaluations;
      d = (f2 - fx) / h;
      if (memory) { memory->slope = d; memory->valid = std::isfinite(d) && d != 0.0; }
    }
    double xn = (d != 0.0 && std::isfinite(d)) ? x - fx / d : std::numeric_limits<double>::quiet_NaN();
    if (bracketed) {
      // Bisect when Newton would leave the bracket or when the last step did not halve |f|
      // (Newton bouncing across a near-discontinuity, e.g. an orifice's laminar floor).
      double a = std::min(neg, pos), b = std::max(neg, pos);
      const bool slow = std::isfinite(f_prev) && std::abs(fx) > 0.5 * std::abs(f_prev);
      if (!(xn > a && xn < b) || slow) xn = 0.5 * (a + b);
    } else if (!std::isfinite(xn)) {
      r.reason = "zero or non-finite derivative and no bracket";
      r.termination = Termination::Stagnation;
      break;
    }
    xn = xn < lo ? lo : (xn > hi ? hi : xn);
    if (xn == x) { r.reason = "stuck at a variable limit"; r.termination = Termination::Stagnation; break; }
    x_prev = x;
    f_prev = fx;
    x = xn;
    fx = f(x);
    ++r.evaluations;
  }
  r.x = x;
  r.f = fx;
  return r;
}

}  // namespace lpesim::solvers
