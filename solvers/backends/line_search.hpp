#pragma once
// The globalisation shared by the `newton` and `broyden` back ends (newton.cpp, broyden.cpp) and
// their common report helpers. Both work in scaled unknowns z = x / variable_scales() and damp
// their steps as the option line_search says:
//
//  natural  Deuflhard's error-oriented damping (NLEQ-ERR, the restricted "natural monotonicity
//           test"; Deuflhard, Newton Methods for Nonlinear Problems, 2004, sect. 3.3.3). With the
//           correction dx = -M r(z) (M = J(z)^-1 for Newton, the current inverse approximation H
//           for Broyden) and, for a damping factor lambda, the simplified correction
//           dxbar = -M r(z + lambda dx) (same factorisation, no new Jacobian), the trial point is
//           accepted when |dxbar| <= (1 - lambda/4) |dx| (2-norms in z). Otherwise lambda becomes
//           min(lambda/2, mu'), mu' = 0.5 |dx| lambda^2 / |dxbar - (1 - lambda) dx|, which is
//           1 / ([omega] |dx|) for the a posteriori estimate [omega] of the affine-covariant
//           Lipschitz constant. An accepted lambda whose mu' is >= 4 lambda is retried once at
//           min(1, mu'), unless the iteration has already changed lambda (as NLEQ1 does, so that
//           reduction and increase cannot cycle). Each iteration starts from the a priori prediction
//           min(1, |dx_prev| |dxbar| / (|dxbar - dx| |dx|) lambda_prev) (the first of a solve
//           from 1). Why not a merit function: the test compares corrections, not residuals, so
//           it is invariant under any rescaling of the equations. 0.5|r|^2 is not: when the
//           linearisation overshoots an unknown whose equation is weighted more heavily than the
//           one driving the step (the start-up's spouting velocity C, C^2 = 2W + 1, with W
//           jumping from 0 to 250 J/kg), |r| grows along the Newton direction and Armijo accepts
//           only tiny steps, while the corrections still contract.
//           A trial point whose residual already meets the tolerance is accepted without the
//           test (convergence is decided by the residual alone; this saves the dxbar solve).
//  armijo   backtracking on f(z) = 0.5 |r(z)|_2^2: z + lambda d is accepted when
//           f(z + lambda d) <= (1 - 2 armijo lambda) f(z), the Armijo condition with the slope
//           -2 f(z) that the linear model B d = -r predicts (exact for Newton, where B = J; for
//           Broyden it is the model's slope, so a direction that is not a descent direction of
//           the true f fails the search and triggers a Jacobian refresh). Backtracking takes the
//           minimiser of the quadratic through f(z), that slope and f(z + lambda d), kept within
//           [0.1, 0.5] lambda.
//  nonmonotone
//           Grippo, Lampariello & Lucidi, "A nonmonotone line search technique for Newton's
//           method", SIAM J. Numer. Anal. 23 (1986) 707-716, on the same f and with the same slope
//           as armijo: z + lambda d is accepted when
//             f(z + lambda d) <= max_{0 <= j <= min(k, M)} f(z_{k-j}) - 2 armijo lambda f(z_k),
//           k counting the points accepted in this solve (z_0 the guess), M = nonmonotone_memory
//           (M = 0 is the armijo test). The backtracking is armijo's. The reference value lets
//           f rise above f(z_k) as long as it stays below the largest of the last M + 1 accepted
//           values, but it never exceeds f(z_0) unless the start allows it: with
//           nonmonotone_start = K > 0 the first K iterations of a solve take the full step
//           whenever its residual is finite (a "nonmonotone start"; a non-finite full step
//           backtracks as usual), and their f values enter the memory, so that after an
//           overshoot the next M iterations are measured against the overshoot's f. Safeguard,
//           a watchdog after Chamberlain, Powell, Lemarechal & Pedersen (Math. Programming Study
//           16, 1982): if an iteration fails after free steps were taken (search failed,
//           Jacobian not finite or singular), the solve goes back to the accepted point with the
//           least f (the guess, if the free steps never did better; no return if the failing
//           point is that point), clears the memory to that point's f and continues without free
//           steps (so GLL from there; at most one return per solve). Unlike Chamberlain et al.,
//           who return to the point where the free steps began, this returns to the best point:
//           a free step that led to a lower f is kept even if it then stalls in a false valley.
//           Not implemented: Zhang & Hager's averaged reference (SIAM J. Optim. 14, 2004).
//  none     full steps.
// A non-finite residual at a trial point counts as a failed test (lambda / 2 for natural,
// lambda / 10 for armijo and nonmonotone). The searches give up below min_step.
//
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "solvers/algebraic_solver.hpp"
#include "solvers/backends/scaled_system.hpp"
#include "solvers/options.hpp"
#include "solvers/report.hpp"

namespace lpesim::solvers::nwt {

// The one scaling layer (scaled_system.hpp) and its helpers, as this file and its users name them.
using scaled::all_finite;
using scaled::finish_report;
using scaled::ScaledSystem;
using scaled::sci;

using Clock = std::chrono::steady_clock;

inline double half_sq(const std::vector<double>& r) {
  double s = 0.0;
  for (double v : r) s += v * v;
  return 0.5 * s;
}

inline double dot(const double* a, const double* b, int n) {
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += a[i] * b[i];
  return s;
}

enum class Globalisation { Natural, Armijo, Nonmonotone, None };

struct LineSearchOptions {
  Globalisation kind = Globalisation::Natural;
  double armijo = 1e-4;
  double min_step = 1e-8;
  int memory = 10;     // nonmonotone: M, the reference is the max over the last M + 1 accepted f
  int free_steps = 0;  // nonmonotone: K, full steps at the start of a solve
};

struct LineSearchOutcome {
  bool ok = false;
  double lambda = 1.0;
  int backtracks = 0;
  bool have_dxbar = false;  // natural: dxbar holds -M r at the accepted point
  bool free = false;        // nonmonotone: a free full step of the start, taken without a test
  std::string why;          // on failure
  Termination term = Termination::Stagnation;
};

inline double norm2(const double* v, int n) { return std::sqrt(dot(v, v, n)); }

// |a - c b|_2
inline double norm2_diff(const double* a, double c, const double* b, int n) {
  double s = 0.0;
  for (int i = 0; i < n; ++i) {
    const double t = a[i] - c * b[i];
    s += t * t;
  }
  return std::sqrt(s);
}

// What the natural monotonicity test carries from one accepted step to the next iteration's
// a priori damping prediction.
struct NaturalHistory {
  bool valid = false;
  double dx_norm = 0.0, lambda = 1.0;
  std::vector<double> dxbar;  // simplified correction at the accepted point, with the old M

  void reset(int n) {
    valid = false;
    dxbar.assign(n, 0.0);
  }
};

// armijo, nonmonotone and none. From (z, r) along d; on success (zt, rt) hold the accepted point.
// f_ref is the nonmonotone reference max_j f(z_{k-j}) (unused by armijo, whose reference is
// f(z)); free_step: accept the full step if its residual is finite (nonmonotone start).
LineSearchOutcome backtracking_search(ScaledSystem& P, const LineSearchOptions& o, double f_ref, bool free_step,
                                      const std::vector<double>& z, const std::vector<double>& r,
                                      const std::vector<double>& d, std::vector<double>& zt, std::vector<double>& rt);

// What the nonmonotone search keeps during one solve: the last M + 1 accepted values of
// f = 0.5|r|^2 (GLL's f(z_{k-j}), j = 0 .. min(k, M)), the free steps left, and the accepted
// point with the least f, to which the watchdog returns.
struct NonmonotoneState {
  std::vector<double> f;  // oldest first, at most M + 1 (M is small: a vector erase is cheap)
  int free_left = 0;
  bool free_taken = false;  // free steps taken since the start or the last return
  int returns = 0;
  double f_best = 0.0;
  std::vector<double> z_best, r_best;

  void start(const LineSearchOptions& o, const std::vector<double>& z, const std::vector<double>& r) {
    f.assign(1, half_sq(r));
    free_left = o.free_steps;
    free_taken = false;
    returns = 0;
    f_best = f[0];
    z_best = z;
    r_best = r;
  }
  double ref() const { return *std::max_element(f.begin(), f.end()); }
  void accepted(const LineSearchOptions& o, bool was_free, const std::vector<double>& z, const std::vector<double>& r) {
    const double fz = half_sq(r);
    if (static_cast<int>(f.size()) > o.memory) f.erase(f.begin());
    f.push_back(fz);
    if (free_left > 0) --free_left;  // the first K iterations, whether their full step was finite or not
    if (was_free) free_taken = true;
    if (fz < f_best) {
      f_best = fz;
      z_best = z;
      r_best = r;
    }
  }
  // After a failed search at (z, r): true if the watchdog goes back to the best point (z, r then
  // hold it), false if the failure stands (no free steps taken, or z is already the best point).
  bool watchdog(std::vector<double>& z, std::vector<double>& r) {
    if (!free_taken || !(f_best < half_sq(r))) return false;
    z = z_best;
    r = r_best;
    f.assign(1, f_best);
    free_left = 0;
    free_taken = false;
    ++returns;
    return true;
  }
  std::string words() const {
    return returns ? " (nonmonotone: " + std::to_string(returns) + " watchdog return to the best point)" : "";
  }
};

// natural. From z along dx (= -M r(z)); solve(rhs, out) applies M (the factorisation this dx came
// from) and returns false if out is not finite. On success (zt, rt) hold the accepted point and,
// if have_dxbar, dxbar = -M r(zt); h is updated for the next iteration's prediction.
template <class Solve>
LineSearchOutcome natural_search(ScaledSystem& P, const LineSearchOptions& o, double tolerance, NaturalHistory& h,
                                 const std::vector<double>& z, const std::vector<double>& dx, std::vector<double>& zt,
                                 std::vector<double>& rt, std::vector<double>& dxbar, Solve&& solve) {
  const int n = P.n();
  const double nd = norm2(dx.data(), n);
  LineSearchOutcome out;
  if (!(nd > 0.0) || !std::isfinite(nd)) {
    out.term = Termination::Stagnation, out.why = "natural monotonicity test impossible: |dx| = " + sci(nd);
    return out;
  }
  double lambda = 1.0;
  if (h.valid) {
    // A priori: mu = 1 / ([omega] |dx|) with [omega] from the change of correction between the
    // previous M (dxbar) and this one (dx) at the same point.
    const double nb = norm2(h.dxbar.data(), n);
    const double mu = h.dx_norm * nb / (norm2_diff(h.dxbar.data(), 1.0, dx.data(), n) * nd) * h.lambda;
    lambda = mu < 1.0 ? mu : 1.0;  // also 1 for NaN or infinity (no measurable nonlinearity)
  }
  if (!(lambda >= o.min_step)) {
    out.lambda = lambda;
    out.term = Termination::Stagnation, out.why = "natural monotonicity test failed at lambda = " + sci(lambda) + " (a priori prediction < min_step " +
              sci(o.min_step) + ")";
    return out;
  }
  bool repeated = false;  // lambda already changed in this iteration: no increase (NLEQ1's QREP)
  for (;;) {
    for (int i = 0; i < n; ++i) zt[i] = z[i] + lambda * dx[i];
    P.project(zt.data());  // the bounds, in scaled units (scaled_system.hpp)
    const bool finite = P.residual(zt.data(), rt.data());
    if (finite && max_norm(rt.data(), n) <= tolerance) {
      out.ok = true;
      out.lambda = lambda;
      return out;
    }
    double next = 0.5 * lambda;
    std::string words = "residual not finite";
    if (finite) {
      for (int i = 0; i < n; ++i) rt[i] = -rt[i];
      const bool dxbar_finite = solve(rt.data(), dxbar.data());
      for (int i = 0; i < n; ++i) rt[i] = -rt[i];
      words = "simplified correction not finite";
      if (dxbar_finite) {
        const double theta = norm2(dxbar.data(), n) / nd;
        // A posteriori: 1 / ([omega] |dx|) from the deviation of dxbar from its linear prediction.
        const double mu = 0.5 * nd * lambda * lambda / norm2_diff(dxbar.data(), 1.0 - lambda, dx.data(), n);
        const double mu1 = mu < 1.0 ? mu : 1.0;
        if (theta <= 1.0 - 0.25 * lambda) {
          if (!repeated && mu1 >= 4.0 * lambda) {
            lambda = mu1;  // the step was far too cautious: try the predicted one
            repeated = true;
            ++out.backtracks;
            continue;
          }
          out.ok = true;
          out.lambda = lambda;
          out.have_dxbar = true;
          h.valid = true;
          h.dx_norm = nd;
          h.lambda = lambda;
          std::copy(dxbar.begin(), dxbar.end(), h.dxbar.begin());
          return out;
        }
        words = "|dxbar|/|dx| = " + sci(theta) + " > 1 - lambda/4";
        if (mu < next) next = mu;  // false for NaN: then lambda / 2
      }
    }
    ++out.backtracks;
    repeated = true;
    if (!(next >= o.min_step)) {
      out.lambda = lambda;
      out.term = Termination::Stagnation, out.why = "natural monotonicity test failed at lambda = " + sci(lambda) + " (" + words + "; next lambda " +
                sci(next) + " < min_step " + sci(o.min_step) + ", " + std::to_string(out.backtracks) +
                " trial points)";
      return out;
    }
    lambda = next;
  }
}

// ---- the report of a newton or broyden solve ------------------------------------------------
inline SolveReport invalid_system(const std::string& why) {
  SolveReport rep;
  rep.converged = false;
  rep.residual_norm = std::numeric_limits<double>::quiet_NaN();
  rep.conclude(Termination::InvalidInput, "invalid system: " + why);
  return rep;
}

inline void finish(ScaledSystem& P, const std::vector<double>& z, const std::vector<double>& r, double* x,
            double tolerance, Clock::time_point t0, SolveReport& rep) {
  const int n = P.n();
  rep.residual_norm = max_norm(r.data(), n);
  rep.converged = rep.residual_norm <= tolerance;  // false for NaN
  P.to_x(z.data(), x);
  rep.residual_evaluations = P.nres;
  rep.jacobian_evaluations = P.njac;
  rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
}

inline std::string converged_words(double norm, double tol, int it) {
  return "|r|max " + sci(norm) + " <= tolerance " + sci(tol) + " after " + std::to_string(it) + " iterations";
}

// The options of the line search, declared (line_search_docs) and read from checked values.
std::vector<OptionDoc> line_search_docs();
LineSearchOptions read_line_search(const OptionValues& o);
// What newton has, and broyden too: tolerance, max_iterations and the line search.
std::vector<OptionDoc> newton_docs();

}  // namespace lpesim::solvers::nwt
