// The `newton` and `broyden` back ends: Newton-type iterations written here, on Eigen::SparseLU (SparseJacobianLU, sparse_lu.hpp).
//
// Both work in scaled unknowns z = x / variable_scales() and share one globalisation, chosen by
// the option line_search:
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
// broyden is "good" Broyden on the inverse, in product form (Kelley, Iterative Methods for Linear
// and Nonlinear Equations, ch. 7): H_k = (I + w_{k-1} s_{k-1}^T) ... (I + w_0 s_0^T) J0^{-1},
// w = (s - H y) / (s^T H y), with J0^{-1} applied through the sparse LU of an exact Jacobian. No
// dense matrix is formed: one application costs one sparse triangular solve plus 4 m n flops for
// m stored updates, and each iteration needs only one application (H_k y = H_k r_new + d_k; under
// natural, H_k r_new = -dxbar of the accepted trial, so the update costs no solve at all).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/scaled_unknowns.hpp"
#include "solvers/backends/sparse_lu.hpp"

namespace lpesim::solvers {
namespace {

using nwt::sci;
using nwt::ScaledUnknowns;
using Clock = std::chrono::steady_clock;

double half_sq(const std::vector<double>& r) {
  double s = 0.0;
  for (double v : r) s += v * v;
  return 0.5 * s;
}

double dot(const double* a, const double* b, int n) {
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

double norm2(const double* v, int n) { return std::sqrt(dot(v, v, n)); }

// |a - c b|_2
double norm2_diff(const double* a, double c, const double* b, int n) {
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
LineSearchOutcome backtracking_search(ScaledUnknowns& P, const LineSearchOptions& o, double f_ref, bool free_step,
                                      const std::vector<double>& z, const std::vector<double>& r,
                                      const std::vector<double>& d, std::vector<double>& zt, std::vector<double>& rt) {
  const int n = P.n();
  const double f0 = half_sq(r);
  const bool nonmonotone = o.kind == Globalisation::Nonmonotone;
  LineSearchOutcome out;
  double lambda = 1.0;
  for (;;) {
    for (int i = 0; i < n; ++i) zt[i] = z[i] + lambda * d[i];
    const bool finite = P.residual(zt.data(), rt.data());
    if (o.kind == Globalisation::None) {
      out.ok = finite;
      out.lambda = 1.0;
      if (!finite) out.term = Termination::InvalidValue, out.why = "residual not finite after the full step";
      return out;
    }
    if (free_step && out.backtracks == 0 && finite) {
      out.ok = true;
      out.lambda = 1.0;
      out.free = true;
      return out;
    }
    double ft = finite ? half_sq(rt) : std::numeric_limits<double>::infinity();
    // f_ref - 2 armijo lambda f0, written so that f_ref = f0 (memory 0) is armijo's test to the bit.
    const double bound = (1.0 - 2.0 * o.armijo * lambda) * f0;
    const bool sufficient = ft <= (nonmonotone ? (f_ref - f0) + bound : bound);
    if (finite && sufficient) {
      out.ok = true;
      out.lambda = lambda;
      return out;
    }
    double next;
    if (!std::isfinite(ft)) {
      next = 0.1 * lambda;
    } else {
      // Quadratic through phi(0) = f0, phi'(0) = -2 f0, phi(lambda) = ft.
      const double c = (ft - f0 + 2.0 * f0 * lambda) / (lambda * lambda);
      next = c > 0.0 ? f0 / c : 0.5 * lambda;
      next = std::clamp(next, 0.1 * lambda, 0.5 * lambda);
    }
    ++out.backtracks;
    if (next < o.min_step) {
      out.ok = false;
      out.lambda = lambda;
      out.term = Termination::Stagnation, out.why = (nonmonotone ? "nonmonotone line search failed: no f = 0.5|r|^2 below the reference " + sci(f_ref) +
                                   " (max over the last " + std::to_string(o.memory + 1) + " accepted; f(z) = " +
                                   sci(f0) + ") less 2 armijo lambda f(z), armijo " + sci(o.armijo)
                             : "line search failed: no sufficient decrease of 0.5|r|^2 (armijo " + sci(o.armijo) + ")") +
                " after " + std::to_string(out.backtracks) + " backtracks, next step fraction " + sci(next) +
                " < min_step " + sci(o.min_step);
      return out;
    }
    lambda = next;
  }
}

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
LineSearchOutcome natural_search(ScaledUnknowns& P, const LineSearchOptions& o, double tolerance, NaturalHistory& h,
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

SolveReport invalid_system(const std::string& why) {
  SolveReport rep;
  rep.converged = false;
  rep.residual_norm = std::numeric_limits<double>::quiet_NaN();
  rep.conclude(Termination::InvalidInput, "invalid system: " + why);
  return rep;
}

void finish(ScaledUnknowns& P, const std::vector<double>& z, const std::vector<double>& r, double* x,
            double tolerance, Clock::time_point t0, SolveReport& rep) {
  const int n = P.n();
  rep.residual_norm = max_norm(r.data(), n);
  rep.converged = rep.residual_norm <= tolerance;  // false for NaN
  P.to_x(z.data(), x);
  rep.residual_evaluations = P.nres;
  rep.jacobian_evaluations = P.njac;
  rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string converged_words(double norm, double tol, int it) {
  return "|r|max " + sci(norm) + " <= tolerance " + sci(tol) + " after " + std::to_string(it) + " iterations";
}

// ---------------------------------------------------------------------------------------------
struct NewtonConfig {
  double tolerance = 1e-8;
  int max_iterations = 50;
  LineSearchOptions ls;
};

class NewtonSolver final : public AlgebraicSolver {
 public:
  explicit NewtonSolver(NewtonConfig c) : c_(c) {}
  std::string name() const override { return "newton"; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    const auto t0 = Clock::now();
    auto bound = P_.bind(system);
    if (bound == ScaledUnknowns::Bind::Invalid) return invalid_system(P_.error());
    const int n = P_.n();
    if (bound == ScaledUnknowns::Bind::Rebuilt) {
      for (auto* v : {&z_, &r_, &d_, &zt_, &rt_, &negr_, &dxbar_}) v->assign(n, 0.0);
      jv_.assign(P_.nnz(), 0.0);
      lu_.build(P_.pattern());
    }
    hist_.reset(n);  // each solve's first iteration tries the full step
    P_.reset_counters();
    P_.to_z(x, z_.data());

    SolveReport rep;
    int it = 0, nsolve = 0;
    std::string why;
    Termination term = Termination::NoConvergence;
    const bool nonmonotone = c_.ls.kind == Globalisation::Nonmonotone;
    if (!P_.residual(z_.data(), r_.data())) {
      term = Termination::InvalidValue, why = "residual not finite at the initial guess";
    } else {
      if (nonmonotone) nm_.start(c_.ls, z_, r_);
      for (;;) {
        const double rn = max_norm(r_.data(), n);
        if (rn <= c_.tolerance) {
          why = converged_words(rn, c_.tolerance, it) + nm_words();
          break;
        }
        if (it >= c_.max_iterations) {
          term = Termination::MaxIterations, why = "max_iterations (" + std::to_string(c_.max_iterations) + ") reached with |r|max " + sci(rn) +
                nm_words();
          break;
        }
        const std::string at = " at iteration " + std::to_string(it + 1);
        // Any failure after free steps of a nonmonotone start: back to the best point.
        auto retreat = [&] { return nonmonotone && nm_.watchdog(z_, r_); };
        if (!P_.jacobian(z_.data(), jv_.data())) {
          if (retreat()) continue;
          term = Termination::InvalidValue, why = "Jacobian not finite" + at + nm_words();
          break;
        }
        std::string lu_why;
        if (!lu_.factorize(jv_.data(), lu_why)) {
          if (retreat()) continue;
          term = Termination::SingularJacobian, why = "Jacobian factorisation failed" + at + " (" + lu_why + ")" + nm_words();
          break;
        }
        for (int i = 0; i < n; ++i) negr_[i] = -r_[i];
        lu_.solve(negr_.data(), d_.data());
        ++nsolve;
        if (!nwt::all_finite(d_.data(), n)) {
          if (retreat()) continue;
          term = Termination::SingularJacobian, why = "Newton step not finite" + at + " (Jacobian numerically singular)" + nm_words();
          break;
        }
        ++it;
        LineSearchOutcome ls;
        if (c_.ls.kind == Globalisation::Natural) {
          ls = natural_search(P_, c_.ls, c_.tolerance, hist_, z_, d_, zt_, rt_, dxbar_,
                              [this, n, &nsolve](const double* b, double* out) {
                                lu_.solve(b, out);
                                ++nsolve;
                                return nwt::all_finite(out, n);
                              });
        } else {
          ls = backtracking_search(P_, c_.ls, nonmonotone ? nm_.ref() : 0.0, nonmonotone && nm_.free_left > 0, z_, r_,
                                   d_, zt_, rt_);
        }
        if (!ls.ok) {
          if (retreat()) continue;  // from the best point, without free steps
          term = ls.term, why = ls.why + at + "; |r|max " + sci(rn) + nm_words();
          break;
        }
        std::swap(z_, zt_);
        std::swap(r_, rt_);
        if (nonmonotone) nm_.accepted(c_.ls, ls.free, z_, r_);
      }
    }
    finish(P_, z_, r_, x, c_.tolerance, t0, rep);
    rep.iterations = it;
    rep.linear_solves = nsolve;
    rep.conclude(term, why);
    return rep;
  }

 private:
  std::string nm_words() const { return c_.ls.kind == Globalisation::Nonmonotone ? nm_.words() : ""; }

  NewtonConfig c_;
  ScaledUnknowns P_;
  SparseJacobianLU lu_;
  NaturalHistory hist_;
  NonmonotoneState nm_;
  std::vector<double> z_, r_, d_, zt_, rt_, negr_, jv_, dxbar_;
};

// ---------------------------------------------------------------------------------------------
struct BroydenConfig {
  double tolerance = 1e-8;
  int max_iterations = 50;
  LineSearchOptions ls;
  bool jacobian_on_failure = true;
  bool reuse_jacobian_across_solves = false;
  int max_updates = 30;
};

class BroydenSolver final : public AlgebraicSolver {
 public:
  explicit BroydenSolver(BroydenConfig c) : c_(c) {}
  std::string name() const override { return "broyden"; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    const auto t0 = Clock::now();
    auto bound = P_.bind(system);
    if (bound == ScaledUnknowns::Bind::Invalid) return invalid_system(P_.error());
    const int n = P_.n();
    if (bound == ScaledUnknowns::Bind::Rebuilt) {
      for (auto* v : {&z_, &r_, &d_, &zt_, &rt_, &q_, &hy_, &s_, &dxbar_}) v->assign(n, 0.0);
      jv_.assign(P_.nnz(), 0.0);
      W_.assign(static_cast<size_t>(n) * c_.max_updates, 0.0);
      S_.assign(static_cast<size_t>(n) * c_.max_updates, 0.0);
      lu_.build(P_.pattern());
      have_lu_ = false;
      m_ = 0;
    }
    if (!c_.reuse_jacobian_across_solves) have_lu_ = false;
    hist_.reset(n);  // each solve's first iteration tries the full step
    P_.reset_counters();
    nsolve_ = 0;
    P_.to_z(x, z_.data());

    SolveReport rep;
    int it = 0, restarts = 0;
    bool fresh = false;      // H is J^{-1} at the current point, with no update on top
    bool have_dir = false;   // d_ = -H r_ for the current H and point
    std::string why;
    Termination term = Termination::NoConvergence;
    const bool nonmonotone = c_.ls.kind == Globalisation::Nonmonotone;
    if (!P_.residual(z_.data(), r_.data())) {
      term = Termination::InvalidValue, why = "residual not finite at the initial guess";
    } else {
      if (nonmonotone) nm_.start(c_.ls, z_, r_);
      for (;;) {
        const double rn = max_norm(r_.data(), n);
        if (rn <= c_.tolerance) {
          why = converged_words(rn, c_.tolerance, it) + restart_words(restarts) + nm_words();
          break;
        }
        if (it >= c_.max_iterations) {
          term = Termination::MaxIterations, why = "max_iterations (" + std::to_string(c_.max_iterations) + ") reached with |r|max " + sci(rn) +
                restart_words(restarts) + nm_words();
          break;
        }
        const std::string at = " at iteration " + std::to_string(it + 1);
        // Any failure (with an exact Jacobian) after free steps of a nonmonotone start: back to
        // the best point, with an exact Jacobian there.
        auto retreat = [&] {
          if (!(nonmonotone && nm_.watchdog(z_, r_))) return false;
          have_lu_ = false;
          return true;
        };
        if (!have_lu_) {
          if (!refresh(why, term)) {
            if (retreat()) continue;
            why += at + nm_words();
            break;
          }
          fresh = true;
          have_dir = false;
        }
        if (!have_dir) {
          apply_h(r_.data(), d_.data());
          for (int i = 0; i < n; ++i) d_[i] = -d_[i];
          have_dir = true;
        }
        if (!nwt::all_finite(d_.data(), n)) {
          if (c_.jacobian_on_failure && !fresh) {
            have_lu_ = false;
            ++restarts;
            continue;
          }
          if (retreat()) continue;
          term = Termination::SingularJacobian, why = "step not finite" + at + " (Jacobian numerically singular)" + nm_words();
          break;
        }
        LineSearchOutcome ls;
        if (c_.ls.kind == Globalisation::Natural) {
          ls = natural_search(P_, c_.ls, c_.tolerance, hist_, z_, d_, zt_, rt_, dxbar_,
                              [this, n](const double* b, double* out) {
                                apply_h(b, out);  // counts the solve
                                return nwt::all_finite(out, n);
                              });
        } else {
          ls = backtracking_search(P_, c_.ls, nonmonotone ? nm_.ref() : 0.0, nonmonotone && nm_.free_left > 0, z_, r_,
                                   d_, zt_, rt_);
        }
        if (!ls.ok) {
          if (c_.jacobian_on_failure && !fresh) {
            have_lu_ = false;  // restart from an exact Jacobian at the current point
            ++restarts;
            continue;
          }
          if (retreat()) continue;
          term = ls.term, why = ls.why + at + (fresh ? " with a Jacobian just computed" : " (jacobian_on_failure is off)") +
                "; |r|max " + sci(rn) + restart_words(restarts) + nm_words();
          break;
        }
        ++it;
        fresh = false;
        for (int i = 0; i < n; ++i) s_[i] = ls.lambda * d_[i];
        std::swap(z_, zt_);
        std::swap(r_, rt_);
        if (nonmonotone) nm_.accepted(c_.ls, ls.free, z_, r_);
        if (m_ == c_.max_updates) {
          have_lu_ = false;  // storage full: restart at the new point
          ++restarts;
          continue;
        }
        // q = H_k r_new; H_k y = q - H_k r_old = q + d. The natural test has computed q already.
        if (ls.have_dxbar) {
          for (int i = 0; i < n; ++i) q_[i] = -dxbar_[i];
        } else {
          apply_h(r_.data(), q_.data());
        }
        for (int i = 0; i < n; ++i) hy_[i] = q_[i] + d_[i];
        const double den = dot(s_.data(), hy_.data(), n);
        const double scale = std::sqrt(dot(s_.data(), s_.data(), n) * dot(hy_.data(), hy_.data(), n));
        if (std::isfinite(den) && std::abs(den) > 1e-12 * scale) {
          double* w = &W_[static_cast<size_t>(m_) * n];
          double* s = &S_[static_cast<size_t>(m_) * n];
          for (int i = 0; i < n; ++i) {
            w[i] = (s_[i] - hy_[i]) / den;
            s[i] = s_[i];
          }
          ++m_;
          const double sq = dot(s, q_.data(), n);
          for (int i = 0; i < n; ++i) d_[i] = -(q_[i] + w[i] * sq);
        } else {
          // s nearly orthogonal to H y: the update would blow up, keep H_k.
          for (int i = 0; i < n; ++i) d_[i] = -q_[i];
        }
        have_dir = true;
      }
    }
    finish(P_, z_, r_, x, c_.tolerance, t0, rep);
    rep.iterations = it;
    rep.linear_solves = nsolve_;
    rep.conclude(term, why);
    return rep;
  }

 private:
  static std::string restart_words(int restarts) {
    return restarts ? " (" + std::to_string(restarts) + " Jacobian restarts)" : "";
  }

  bool refresh(std::string& why, Termination& term) {
    m_ = 0;
    have_lu_ = false;
    if (!P_.jacobian(z_.data(), jv_.data())) {
      term = Termination::InvalidValue, why = "Jacobian not finite";
      return false;
    }
    std::string lu_why;
    if (!lu_.factorize(jv_.data(), lu_why)) {
      term = Termination::SingularJacobian, why = "Jacobian factorisation failed (" + lu_why + ")";
      return false;
    }
    have_lu_ = true;
    return true;
  }

  // out = H v, applying J0^{-1} first and then the updates oldest first.
  void apply_h(const double* v, double* out) {
    const int n = P_.n();
    lu_.solve(v, out);
    ++nsolve_;
    for (int k = 0; k < m_; ++k) {
      const double* w = &W_[static_cast<size_t>(k) * n];
      const double* s = &S_[static_cast<size_t>(k) * n];
      const double a = dot(s, out, n);
      for (int i = 0; i < n; ++i) out[i] += a * w[i];
    }
  }

  std::string nm_words() const { return c_.ls.kind == Globalisation::Nonmonotone ? nm_.words() : ""; }

  BroydenConfig c_;
  ScaledUnknowns P_;
  SparseJacobianLU lu_;
  bool have_lu_ = false;
  int m_ = 0, nsolve_ = 0;
  std::vector<double> W_, S_;
  NaturalHistory hist_;
  NonmonotoneState nm_;
  std::vector<double> z_, r_, d_, zt_, rt_, q_, hy_, s_, jv_, dxbar_;
};

// ---------------------------------------------------------------------------------------------
std::vector<OptionDoc> line_search_docs() {
  return {
      {"line_search", "natural",
       "natural: Deuflhard's damping by the natural monotonicity test |dxbar| <= (1 - lambda/4) |dx| on "
       "simplified corrections in scaled unknowns (NLEQ-ERR; invariant under equation scaling); armijo: "
       "backtracking on 0.5|r|^2; nonmonotone: Grippo-Lampariello-Lucidi backtracking, f(z + lambda d) <= "
       "max of f over the last nonmonotone_memory + 1 accepted points - 2 armijo lambda f(z); none: full steps "
       "(the old values true and false mean armijo and none)"},
      {"armijo", "1e-4",
       "sufficient-decrease constant of the Armijo and nonmonotone tests, in (0, 1) (line_search=armijo, nonmonotone)"},
      {"min_step", "1e-8",
       "smallest damping factor lambda tried before the step is reported as failed (natural, armijo, nonmonotone)"},
      {"nonmonotone_memory", "10",
       "M >= 0: the nonmonotone reference is the max of 0.5|r|^2 over the last M + 1 accepted points of the solve "
       "(0 is the Armijo test) (line_search=nonmonotone only)"},
      {"nonmonotone_start", "0",
       "K >= 0: the first K iterations of a solve take the full step whenever its residual is finite, their "
       "0.5|r|^2 entering the memory; if a search fails later, a watchdog returns once to the accepted point "
       "with the least 0.5|r|^2 and continues without free steps (line_search=nonmonotone only)"},
  };
}

LineSearchOptions read_line_search(const OptionMap& o) {
  LineSearchOptions ls;
  const std::string v = o.get_string("line_search", "natural");
  if (v == "natural") {
    ls.kind = Globalisation::Natural;
  } else if (v == "armijo") {
    ls.kind = Globalisation::Armijo;
  } else if (v == "nonmonotone") {
    ls.kind = Globalisation::Nonmonotone;
  } else if (v == "none") {
    ls.kind = Globalisation::None;
  } else {
    // Before the choice existed the option was a boolean: true was the Armijo search.
    bool old = true;
    try {
      old = o.get_bool("line_search", true);
    } catch (const OptionError&) {
      throw OptionError("option 'line_search': must be natural, armijo, nonmonotone or none (or the old booleans: "
                        "true = armijo, false = none), not '" + v + "'");
    }
    ls.kind = old ? Globalisation::Armijo : Globalisation::None;
  }
  ls.armijo = fraction_option(o, "armijo", 1e-4);
  ls.min_step = fraction_option(o, "min_step", 1e-8);
  ls.memory = count_option(o, "nonmonotone_memory", 10, 0);
  ls.free_steps = count_option(o, "nonmonotone_start", 0, 0);
  return ls;
}

std::vector<OptionDoc> newton_docs() {
  std::vector<OptionDoc> d = {nwt::tolerance_doc(), nwt::max_iterations_doc()};
  for (auto& o : line_search_docs()) d.push_back(o);
  return d;
}

std::vector<OptionDoc> broyden_docs() {
  std::vector<OptionDoc> d = newton_docs();
  d.push_back({"jacobian_on_failure", "true",
               "when the damping fails (or the step is not finite) with an updated matrix, recompute the "
               "exact Jacobian at the current point and retry"});
  d.push_back({"reuse_jacobian_across_solves", "false",
               "true: start a solve from the factorised Jacobian and the rank-one updates left by the previous "
               "solve; false: exact Jacobian at the start of every solve"});
  d.push_back({"max_updates", "30",
               "rank-one updates stored (2 vectors each) before the Jacobian is recomputed at the current point"});
  return d;
}

}  // namespace

std::vector<BackendInfo> newton_backends() {
  std::vector<BackendInfo> v;
  {
    BackendInfo b;
    b.name = "newton";
    b.kind = BackendKind::Algebraic;
    b.summary =
        "Newton, exact Jacobian every iteration, Eigen SparseLU, damped by Deuflhard's natural monotonicity test "
        "(or Armijo or nonmonotone GLL backtracking, or full steps)";
    b.options = newton_docs();
    b.make = [docs = b.options](const OptionMap& o) -> std::unique_ptr<AlgebraicSolver> {
      o.check_known("newton", docs);
      NewtonConfig c;
      c.tolerance = positive_option(o, "tolerance", 1e-8);
      c.max_iterations = count_option(o, "max_iterations", 50, 1);
      c.ls = read_line_search(o);
      return std::make_unique<NewtonSolver>(c);
    };
    v.push_back(std::move(b));
  }
  {
    BackendInfo b;
    b.name = "broyden";
    b.kind = BackendKind::Algebraic;
    b.summary =
        "good Broyden on the inverse (product form over a sparse LU of an exact Jacobian), natural monotonicity "
        "test with the current inverse (or Armijo, nonmonotone GLL, or full steps), Jacobian restarts";
    b.options = broyden_docs();
    b.make = [docs = b.options](const OptionMap& o) -> std::unique_ptr<AlgebraicSolver> {
      o.check_known("broyden", docs);
      BroydenConfig c;
      c.tolerance = positive_option(o, "tolerance", 1e-8);
      c.max_iterations = count_option(o, "max_iterations", 50, 1);
      c.ls = read_line_search(o);
      c.jacobian_on_failure = o.get_bool("jacobian_on_failure", true);
      c.reuse_jacobian_across_solves = o.get_bool("reuse_jacobian_across_solves", false);
      c.max_updates = count_option(o, "max_updates", 30, 1);
      return std::make_unique<BroydenSolver>(c);
    };
    v.push_back(std::move(b));
  }
  return v;
}

}  // namespace lpesim::solvers
