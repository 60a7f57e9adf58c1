// The `homotopy` back end: the Newton (global) homotopy traced by predictor-corrector
// continuation in the homotopy parameter, written here on the sparse LU of sparse_lu.hpp.
//
//   H(z, lambda) = r(z) - (1 - lambda) r(z0),   z = x / variable_scales(),
//
// has the solution z = z0 at lambda = 0 and is the system itself at lambda = 1; the path
// z(lambda) from z0 keeps every residual at the same fraction 1 - lambda of its starting value,
// so no equation can overshoot on the way (Allgower & Georg, Introduction to Numerical
// Continuation Methods, Springer 1990 / SIAM 2003, the "global homotopy", whose tangent
// dz/dlambda = -J(z)^-1 r(z0) is the Newton direction at z0 (Smale's global Newton method)).
// OpenModelica solves hard initialisation problems with an adaptive global homotopy
// (M. Sielemann, F. Casella, M. Otter et al., "Robust initialization of differential-algebraic
// equations using homotopy", 8th International Modelica Conference, 2011), but on the model's
// own homotopy(actual, simplified) operators, which need a simplified model; the Newton
// homotopy needs nothing but r, which is all an AlgebraicSystem gives. As OpenModelica tries
// the plain problem first, the default first step here is the whole way (initial_step = 1): the
// tangent predictor from z0 is then the full Newton step, the corrector is Newton on r, and only
// if that corrector fails does the continuation take smaller lambda steps.
//
// One continuation step from an accepted point (z, lambda) with step h:
//   lambda' = min(1, lambda + h);
//   predictor: tangent, z_p = z + (lambda' - lambda) t with J t = -r(z0), J from the latest
//     factorisation (at z0 for the first step, else at the previous corrector's last iterate but
//     one: no extra Jacobian); or secant, z_p = z + (lambda' - lambda) / (lambda - lambda_prev)
//     (z - z_prev) (the first step uses the tangent);
//   corrector: Newton on H(., lambda') from z_p, a new Jacobian each iteration, full steps,
//     until |H|max <= max(tolerance, corrector_tolerance |r(z0)|max) (at lambda' = 1:
//     tolerance, so that the last corrector is Newton on r to the final tolerance). The default
//     1e-6 keeps the points close to the path: on the re400 start-up, 1e-3 and 1e-4 let the
//     continuation drift off the path at t = 0.1001 s and stall there (lambda ~ 0.05 and 0.016),
//     1e-5 and tighter reach the end. It fails if
//     a residual or step is not finite, the Jacobian cannot be factorised, a correction is not
//     smaller than contraction times the previous one (|d_j|_2 > contraction |d_{j-1}|_2: the
//     predictor left Newton's region of contraction), or corrector_iterations are used up.
//   accepted: h doubles if the corrector needed at most 2 iterations; rejected: h halves, from
//     the same point, and the solve fails once h < min_step (e.g. at a turning point of the path
//     in lambda, where J is singular: natural-parameter continuation does not go round it, an
//     arclength parameterisation would) or max_steps steps (accepted and rejected) are used.
// On failure the last accepted point of the path is returned (|r| <= about (1 - lambda)
// |r(z0)| there). Counts: iterations = corrector iterations over all steps, accepted or not;
// linear_solves = corrector solves + tangent solves; residual and Jacobian evaluations are the
// model calls.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/scaled_system.hpp"
#include "solvers/backends/sparse_lu.hpp"

namespace lpesim::solvers {
namespace {

using scaled::sci;
using scaled::ScaledSystem;
using Clock = std::chrono::steady_clock;

// lambda with enough digits to tell close steps apart.
std::string lam_str(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

double norm2(const std::vector<double>& v) {
  double s = 0.0;
  for (double a : v) s += a * a;
  return std::sqrt(s);
}

enum class Predictor { Tangent, Secant };

struct HomotopyConfig {
  SparseJacobianLU::Method lu = SparseJacobianLU::Method::Klu;
  double tolerance = 1e-8;
  double initial_step = 1.0;
  double min_step = 1e-6;
  int max_steps = 100;
  int corrector_iterations = 10;
  double corrector_tolerance = 1e-6;
  double contraction = 0.5;
  Predictor predictor = Predictor::Tangent;
};

class HomotopySolver final : public AlgebraicSolver {
 public:
  explicit HomotopySolver(HomotopyConfig c) : c_(c), lu_(c.lu) {}
  std::string name() const override { return "homotopy"; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    const auto t0 = Clock::now();
    SolveReport rep;
    auto bound = P_.bind(system);
    if (bound == ScaledSystem::Bind::Invalid) {
      rep.converged = false;
      rep.residual_norm = std::numeric_limits<double>::quiet_NaN();
      rep.conclude(Termination::InvalidInput, "invalid system: " + P_.error());
      return rep;
    }
    const int n = P_.n();
    if (bound == ScaledSystem::Bind::Rebuilt) {
      for (auto* v : {&z_, &r0_, &t_, &zprev_, &zc_, &h_, &d_, &negh_}) v->assign(n, 0.0);
      jv_.assign(P_.nnz(), 0.0);
      lu_.build(P_.pattern());
    }
    P_.reset_counters();
    P_.to_z(x, z_.data());
    it_ = nsolve_ = 0;

    int steps = 0, accepted = 0, rejected = 0;
    double lambda = 0.0, lambda_prev = 0.0, h = c_.initial_step;
    bool have_prev = false;
    std::string why;
    Termination term = Termination::NoConvergence;
    if (!P_.residual(z_.data(), r0_.data())) {
      term = Termination::InvalidValue, why = "residual not finite at the initial guess";
    } else if (const double rn0 = max_norm(r0_.data(), n); rn0 <= c_.tolerance) {
      why = "|r|max " + sci(rn0) + " <= tolerance " + sci(c_.tolerance) + " at the initial guess";
    } else {
      const double tol_path = std::max(c_.tolerance, c_.corrector_tolerance * rn0);
      // The tangent at z0 needs J(z0); later ones reuse the corrector's last factorisation.
      std::string fail;
      if (!factorize_at(z_, fail) || !tangent(fail)) {
        term = Termination::SingularJacobian, why = fail + " at lambda = 0 (tangent)";
      } else {
        std::string last_failure;
        for (;;) {
          if (steps >= c_.max_steps) {
            term = Termination::MaxIterations, why = "max_steps (" + std::to_string(c_.max_steps) + ") reached at lambda = " + lam_str(lambda) +
                  (last_failure.empty() ? "" : "; last rejected step: " + last_failure);
            break;
          }
          const double lam = lambda + h >= 1.0 ? 1.0 : lambda + h;
          const double dl = lam - lambda;
          // Predictor.
          if (c_.predictor == Predictor::Secant && have_prev) {
            const double a = dl / (lambda - lambda_prev);
            for (int i = 0; i < n; ++i) zc_[i] = z_[i] + a * (z_[i] - zprev_[i]);
          } else {
            for (int i = 0; i < n; ++i) zc_[i] = z_[i] + dl * t_[i];
          }
          P_.project(zc_.data());  // the bounds, in scaled units (scaled_system.hpp)
          ++steps;
          int used = 0;
          std::string cfail;
          const bool ok = correct(lam, lam == 1.0 ? c_.tolerance : tol_path, used, cfail);
          if (ok) {
            ++accepted;
            std::swap(zprev_, z_);
            std::swap(z_, zc_);
            lambda_prev = lambda;
            lambda = lam;
            have_prev = true;
            if (lambda == 1.0) {
              why = "|r|max " + sci(max_norm(h_.data(), n)) + " <= tolerance " + sci(c_.tolerance) +
                    " at lambda = 1";
              break;
            }
            // New tangent from the corrector's last factorisation (none if it took no iteration:
            // keep the old one).
            if (c_.predictor == Predictor::Tangent && used > 0 && !tangent(fail)) {
              term = Termination::SingularJacobian, why = fail + " at lambda = " + lam_str(lambda) + " (tangent)";
              break;
            }
            if (used <= 2) h = std::min(2.0 * h, 1.0);
          } else {
            ++rejected;
            last_failure = "lambda " + lam_str(lambda) + " -> " + lam_str(lam) + ": " + cfail;
            h *= 0.5;
            if (h < c_.min_step) {
              term = Termination::Stagnation, why = "continuation step " + sci(h) + " < min_step " + sci(c_.min_step) + " at lambda = " +
                    lam_str(lambda) + " (last rejected step: " + last_failure + ")";
              break;
            }
          }
        }
      }
    }
    // z_ is the last accepted point (z0 if none): report there.
    scaled::finish_report(P_, z_.data(), x, c_.tolerance, t0, rep);
    rep.iterations = it_;
    rep.linear_solves = nsolve_;
    rep.conclude(term, why + "; " + std::to_string(steps) + " continuation steps (" + std::to_string(accepted) +
                           " accepted, " + std::to_string(rejected) + " rejected), " + std::to_string(it_) +
                           " corrector iterations");
    return rep;
  }

 private:
  bool factorize_at(const std::vector<double>& z, std::string& why) {
    if (!P_.jacobian(z.data(), jv_.data())) {
      why = "Jacobian not finite";
      return false;
    }
    std::string lu_why;
    if (!lu_.factorize(jv_.data(), lu_why)) {
      why = "Jacobian factorisation failed (" + lu_why + ")";
      return false;
    }
    return true;
  }

  // t = -J^-1 r(z0) with the current factorisation.
  bool tangent(std::string& why) {
    const int n = P_.n();
    for (int i = 0; i < n; ++i) negh_[i] = -r0_[i];
    lu_.solve(negh_.data(), t_.data());
    ++nsolve_;
    if (!scaled::all_finite(t_.data(), n)) {
      why = "tangent not finite (Jacobian numerically singular)";
      return false;
    }
    return true;
  }

  // h_ = r(zc) - (1 - lam) r0; false if r is not finite.
  bool homotopy_residual(double lam) {
    const int n = P_.n();
    if (!P_.residual(zc_.data(), h_.data())) return false;
    for (int i = 0; i < n; ++i) h_[i] -= (1.0 - lam) * r0_[i];
    return true;
  }

  // Newton on H(., lam) from zc_; on success zc_ is the corrected point and h_ its H.
  bool correct(double lam, double tol, int& used, std::string& why) {
    const int n = P_.n();
    double prev = std::numeric_limits<double>::infinity();
    for (;;) {
      if (!homotopy_residual(lam)) {
        why = used == 0 ? "residual not finite at the predicted point" : "residual not finite in the corrector";
        return false;
      }
      const double hn = max_norm(h_.data(), n);
      if (hn <= tol) return true;
      if (used >= c_.corrector_iterations) {
        why = "corrector_iterations (" + std::to_string(c_.corrector_iterations) + ") used, |H|max " + sci(hn);
        return false;
      }
      if (!factorize_at(zc_, why)) return false;
      for (int i = 0; i < n; ++i) negh_[i] = -h_[i];
      lu_.solve(negh_.data(), d_.data());
      ++nsolve_;
      ++used;
      ++it_;
      if (!scaled::all_finite(d_.data(), n)) {
        why = "corrector step not finite (Jacobian numerically singular)";
        return false;
      }
      const double dn = norm2(d_);
      if (dn > c_.contraction * prev) {
        why = "corrector not contracting: |d_j|/|d_j-1| = " + sci(dn / prev) + " > contraction " + sci(c_.contraction) +
              " (|d_j| " + sci(dn) + ")";
        return false;
      }
      prev = dn;
      for (int i = 0; i < n; ++i) zc_[i] += d_[i];
      P_.project(zc_.data());
    }
  }

  HomotopyConfig c_;
  ScaledSystem P_;
  SparseJacobianLU lu_;
  int it_ = 0, nsolve_ = 0;
  std::vector<double> z_, r0_, t_, zprev_, zc_, h_, d_, negh_, jv_;
};

std::vector<OptionDoc> homotopy_docs() {
  return {
      scaled::tolerance_doc(),
      real_option("initial_step", "1", {0.0, 1.0, true, false},
                  "first lambda step, in (0, 1]; 1 tries the whole way first (the tangent predictor from z0 is the "
                  "Newton step, the corrector Newton on r) and halves on failure"),
      real_option("min_step", "1e-6", fraction(),
                  "the solve fails when a rejected step has halved the lambda step below this (at most initial_step)"),
      integer_option("max_steps", "100", at_least(1), "cap on continuation steps per solve, accepted and rejected"),
      integer_option("corrector_iterations", "10", at_least(1),
                     "cap on Newton iterations of one corrector (full steps, new Jacobian each)"),
      real_option("corrector_tolerance", "1e-6", positive(),
                  "a corrector at lambda < 1 stops at |H|max <= max(tolerance, this * |r(z0)|max); at lambda = 1 at "
                  "tolerance"),
      real_option("contraction", "0.5", fraction(),
                  "a corrector fails when a correction is not smaller than this times the previous one, in (0, 1)"),
      choice_option("predictor", "tangent", {"tangent", "secant"},
                    "tangent: J t = -r(z0) with the latest factorisation (one solve per accepted step); secant: "
                    "through the last two path points (the first step uses the tangent)"),
      sparse_lu_option_doc(),
  };
}

}  // namespace

std::vector<BackendInfo> homotopy_backends() {
  BackendInfo b;
  b.name = "homotopy";
  b.kind = BackendKind::Algebraic;
  b.summary =
      "Newton (global) homotopy r(z) - (1 - lambda) r(z0) traced from lambda = 0 to 1, tangent or secant "
      "predictor, Newton corrector, adaptive lambda steps (first step the whole way), sparse LU (KLU or Eigen SparseLU)";
  b.options = homotopy_docs();
  b.make = [docs = b.options](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
    const OptionValues o("homotopy", docs, m);
    HomotopyConfig c;
    c.tolerance = o.real("tolerance");
    c.initial_step = o.real("initial_step");
    c.min_step = o.real("min_step");
    if (c.min_step > c.initial_step) throw o.error("min_step", "must not exceed initial_step (" + o.text("initial_step") + ")");
    c.max_steps = o.integer("max_steps");
    c.corrector_iterations = o.integer("corrector_iterations");
    c.corrector_tolerance = o.real("corrector_tolerance");
    c.contraction = o.real("contraction");
    c.predictor = o.text("predictor") == "secant" ? Predictor::Secant : Predictor::Tangent;
    c.lu = sparse_lu_method(o);
    return std::make_unique<HomotopySolver>(c);
  };
  return {std::move(b)};
}

}  // namespace lpesim::solvers
