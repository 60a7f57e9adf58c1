// nlopt-lbfgs, nlopt-slsqp, nlopt-sbplx: NLopt's general minimisers applied to
// f(z) = 0.5 |r(z)|^2, with the exact gradient J^T r for the first two. They see a scalar
// function, not the residual vector, so they cannot use the structure a least-squares or
// root-finding method exploits: they are here for comparison, not for speed.
//
// The C API is used, not nlopt.hpp: the C++ wrapper throws on roundoff-limited and forced
// stops, and a solve must not throw.
#include <nlopt.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/scaled_system.hpp"

namespace lpesim::solvers {
namespace {

struct NloptConfig {
  std::string name;
  nlopt_algorithm algorithm = NLOPT_LD_LBFGS;
  bool uses_gradient = true;
  double tolerance = 1e-8;
  int max_evaluations = 500;
  double xtol_rel = 1e-12;
  double ftol_rel = 1e-14;
  double initial_step = 0.1;  // derivative-free only
};

class NloptSolver final : public AlgebraicSolver {
 public:
  explicit NloptSolver(NloptConfig cfg) : cfg_(std::move(cfg)) {}
  ~NloptSolver() override {
    if (opt_) nlopt_destroy(opt_);
  }
  NloptSolver(const NloptSolver&) = delete;
  NloptSolver& operator=(const NloptSolver&) = delete;

  std::string name() const override { return cfg_.name; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    SolveReport rep;
    bool rebuilt = false;
    const double* z0 = nullptr;
    if (scaled::begin_solve(P_, system, x, cfg_.tolerance, rep, rebuilt, z0)) return rep;
    if (rebuilt || !opt_) {
      std::string err = build();
      if (!err.empty()) {
        P_.finish(z0, x, rep);
        rep.converged = false;
        rep.conclude(Termination::LibraryError, "NLopt set-up failed: " + err);
        return rep;
      }
    }

    std::copy(z0, z0 + P_.n(), z_.begin());
    std::copy(z0, z0 + P_.n(), best_z_.begin());
    best_f_ = HUGE_VAL;
    evaluations_ = 0;
    capped_ = false;
    double f = 0.0;
    nlopt_result res = nlopt_optimize(opt_, z_.data(), &f);

    // The best point evaluated, not z_: after a forced stop NLopt's x may be a trial point.
    double norm = P_.finish(best_z_.data(), x, rep);
    // NLopt exposes no iteration count; every evaluation is one residual (and gradient).
    rep.iterations = evaluations_;
    rep.linear_solves = 0;
    std::string lib = std::string("NLopt ") + nlopt_result_to_string(res);
    if (capped_) {
      lib = "stopped by the adapter at the cap; " + lib;
    } else if (res < 0 && res != NLOPT_FORCED_STOP) {
      const char* msg = nlopt_get_errmsg(opt_);
      if (msg && *msg) lib += ": " + std::string(msg);
    }
    if (rep.converged) {
      rep.conclude(Termination::Converged, P_.describe_success(norm, P_.solved() ? "stopped once solved" : lib));
    } else if (capped_ || res == NLOPT_MAXEVAL_REACHED) {
      rep.conclude(std::isnan(norm) ? Termination::InvalidValue : Termination::MaxEvaluations,
                   P_.describe_failure(norm, false, "max_iterations (" + std::to_string(cfg_.max_evaluations) +
                                                        " evaluations) reached; " + lib));
    } else {
      // Tolerance stops (and roundoff-limited) mean the minimiser found no more decrease.
      bool stationary = res == NLOPT_SUCCESS || res == NLOPT_FTOL_REACHED || res == NLOPT_XTOL_REACHED ||
                        res == NLOPT_ROUNDOFF_LIMITED;
      rep.conclude(std::isnan(norm)               ? Termination::InvalidValue
                   : stationary                   ? Termination::NoConvergence
                   : res == NLOPT_MAXTIME_REACHED ? Termination::WallTime
                   : res == NLOPT_INVALID_ARGS    ? Termination::InvalidInput
                                                  : Termination::LibraryError,
                   P_.describe_failure(norm, stationary, lib));
    }
    return rep;
  }

 private:
  static double objective(unsigned n, const double* z, double* grad, void* data) {
    auto* s = static_cast<NloptSolver*>(data);
    // NLopt's own maxeval test can let one more evaluation through; the cap is ours, exactly.
    if (s->evaluations_ >= s->cfg_.max_evaluations) {
      s->capped_ = true;
      nlopt_force_stop(s->opt_);
      if (grad) std::fill(grad, grad + n, 0.0);
      return HUGE_VAL;
    }
    ++s->evaluations_;
    const double* r = s->P_.residual(z);
    if (!r) {
      // Outside the model's domain: an infinitely bad point makes the line searches back off.
      if (grad) std::fill(grad, grad + n, 0.0);
      return HUGE_VAL;
    }
    double f = 0.0;
    for (unsigned i = 0; i < n; ++i) f += 0.5 * r[i] * r[i];
    if (f < s->best_f_) {
      s->best_f_ = f;
      std::copy(z, z + n, s->best_z_.begin());
    }
    if (s->P_.solved()) {
      // Solved: stop now, and do not spend a Jacobian on a gradient nobody will use.
      if (grad) std::fill(grad, grad + n, 0.0);
      nlopt_force_stop(s->opt_);
      return f;
    }
    if (grad) {
      std::fill(grad, grad + n, 0.0);
      const double* J = s->P_.jacobian(z);
      if (!J) return HUGE_VAL;
      const SparsityPattern& p = s->P_.pattern();
      for (unsigned i = 0; i < n; ++i)
        for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) grad[p.col[k]] += J[k] * r[i];
    }
    return f;
  }

  std::string build() {
    if (opt_) nlopt_destroy(opt_);
    const unsigned n = static_cast<unsigned>(P_.n());
    opt_ = nlopt_create(cfg_.algorithm, n);
    if (!opt_) return "nlopt_create failed";
    z_.assign(n, 0.0);
    best_z_.assign(n, 0.0);
    auto ok = [&](nlopt_result r, const char* what) -> std::string {
      return r > 0 ? std::string() : std::string(what) + ": " + nlopt_result_to_string(r);
    };
    std::string e;
    // Infinite entries are NLopt's own "unbounded" (ScaledProblem turns the kNoBound markers into them).
    if (e.empty()) e = ok(nlopt_set_lower_bounds(opt_, P_.lower_z().data()), "lower bounds");
    if (e.empty()) e = ok(nlopt_set_upper_bounds(opt_, P_.upper_z().data()), "upper bounds");
    if (e.empty()) e = ok(nlopt_set_min_objective(opt_, &NloptSolver::objective, this), "objective");
    // 0.5 |r|_2^2 <= 0.5 tol^2 implies |r|max <= tol; the evaluation-level check stops earlier
    // when |r|max is within tolerance but |r|_2 is not yet.
    if (e.empty()) e = ok(nlopt_set_stopval(opt_, 0.5 * cfg_.tolerance * cfg_.tolerance), "stopval");
    if (e.empty()) e = ok(nlopt_set_xtol_rel(opt_, cfg_.xtol_rel), "xtol_rel");
    if (e.empty()) e = ok(nlopt_set_ftol_rel(opt_, cfg_.ftol_rel), "ftol_rel");
    if (e.empty()) e = ok(nlopt_set_maxeval(opt_, cfg_.max_evaluations), "maxeval");
    if (e.empty() && !cfg_.uses_gradient) e = ok(nlopt_set_initial_step1(opt_, cfg_.initial_step), "initial_step");
    if (!e.empty()) {
      nlopt_destroy(opt_);
      opt_ = nullptr;
    }
    return e;
  }

  NloptConfig cfg_;
  nlopt_opt opt_ = nullptr;  // one per bound system: its dimension is fixed at creation
  scaled::ScaledSystem P_;
  std::vector<double> z_, best_z_;
  double best_f_ = HUGE_VAL;
  int evaluations_ = 0;
  bool capped_ = false;
};

struct Variant {
  const char* name;
  nlopt_algorithm algorithm;
  bool uses_gradient;
  int default_max;
  const char* summary;
};

BackendInfo nlopt_info(const Variant& v) {
  BackendInfo b;
  b.name = v.name;
  b.kind = BackendKind::Algebraic;
  b.summary = v.summary;
  const std::string max_default = std::to_string(v.default_max);
  b.options = {
      scaled::tolerance_doc(),
      integer_option("max_iterations", max_default, at_least(1),
                     v.uses_gradient ? "cap on objective evaluations (NLopt maxeval; each is one residual and one "
                                       "Jacobian)"
                                     : "cap on objective evaluations (NLopt maxeval; each is one residual)"),
      real_option("xtol_rel", "1e-12", nonnegative(), "NLopt relative step stop; tight so that `tolerance` decides"),
      real_option("ftol_rel", "1e-14", nonnegative(),
                  "NLopt relative objective-change stop; tight so that `tolerance` decides"),
  };
  if (!v.uses_gradient)
    b.options.push_back(real_option("initial_step", "0.1", positive(), "initial simplex step, in scaled unknowns"));
  const std::string name = b.name;
  const std::vector<OptionDoc> docs = b.options;
  const Variant var = v;
  b.make = [name, docs, var](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
    const OptionValues opts(name, docs, m);
    NloptConfig c;
    c.name = name;
    c.algorithm = var.algorithm;
    c.uses_gradient = var.uses_gradient;
    c.tolerance = opts.real("tolerance");
    c.max_evaluations = opts.integer("max_iterations");
    c.xtol_rel = opts.real("xtol_rel");
    c.ftol_rel = opts.real("ftol_rel");
    if (!var.uses_gradient) c.initial_step = opts.real("initial_step");
    return std::make_unique<NloptSolver>(std::move(c));
  };
  return b;
}

}  // namespace

std::vector<BackendInfo> nlopt_backends() {
  static const Variant variants[] = {
      {"nlopt-lbfgs", NLOPT_LD_LBFGS, true, 500,
       "NLopt L-BFGS on 0.5|r|^2 with exact gradient J^T r, bounds respected (general minimiser, for comparison)"},
      {"nlopt-slsqp", NLOPT_LD_SLSQP, true, 500,
       "NLopt SLSQP on 0.5|r|^2 with exact gradient J^T r, bounds respected (general minimiser, for comparison)"},
      {"nlopt-sbplx", NLOPT_LN_SBPLX, false, 20000,
       "NLopt Subplex on 0.5|r|^2, DERIVATIVE-FREE (residuals only, no Jacobian), bounds respected; slow baseline"},
  };
  std::vector<BackendInfo> v;
  for (const Variant& var : variants) v.push_back(nlopt_info(var));
  return v;
}

}  // namespace lpesim::solvers
