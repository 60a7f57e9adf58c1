// minpack-hybrj: MINPACK's hybrj (through cminpack), Powell's hybrid dogleg method with an exact
// Jacobian and Broyden rank-one updates between Jacobian evaluations: the algorithm behind
// scipy.optimize.fsolve. It is a root finder (not a least-squares method) and has no bounds.
//
// hybrj works on a dense column-major Jacobian; the model's sparse one is scattered into it.
#include <cminpack.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/scaled_system.hpp"

namespace lpesim::solvers {
namespace {

struct MinpackConfig {
  std::string name = "minpack-hybrj";
  double tolerance = 1e-8;
  int max_iterations = 50;
  int maxfev = 0;  // 0: 100 (n + 1), as hybrj1
  double xtol = 1e-10;
  int mode = 2;
  double factor = 100.0;
};

// Our reasons for stopping hybrj from the callback (it reports them back as info).
constexpr int kSolved = -1, kResidualNotFinite = -2, kJacobianNotFinite = -3, kIterationCap = -4;

class MinpackSolver final : public AlgebraicSolver {
 public:
  explicit MinpackSolver(MinpackConfig cfg) : cfg_(std::move(cfg)) {}
  std::string name() const override { return cfg_.name; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    SolveReport rep;
    bool rebuilt = false;
    const double* z0 = nullptr;
    if (scaled::begin_solve(P_, system, x, cfg_.tolerance, rep, rebuilt, z0)) return rep;
    const int n = P_.n();
    if (rebuilt || static_cast<int>(z_.size()) != n) {
      z_.assign(n, 0.0);
      fvec_.assign(n, 0.0);
      fjac_.assign(static_cast<size_t>(n) * n, 0.0);
      r_.assign(static_cast<size_t>(n) * (n + 1) / 2, 0.0);
      qtf_.assign(n, 0.0);
      wa_.assign(4 * static_cast<size_t>(n), 0.0);
      diag_.assign(n, 1.0);
    }
    std::copy(z0, z0 + n, z_.begin());
    // Mode 2 with unit diag: the unknowns are already scaled by the model's typical values.
    // Mode 1 lets hybrj rescale from the Jacobian's column norms; it overwrites diag.
    std::fill(diag_.begin(), diag_.end(), 1.0);
    trials_ = 0;
    const int maxfev = cfg_.maxfev > 0 ? cfg_.maxfev : 100 * (n + 1);
    int nfev = 0, njev = 0;
    double* wa = wa_.data();
    int info = hybrj(&MinpackSolver::fcn, this, n, z_.data(), fvec_.data(), fjac_.data(), n, cfg_.xtol, maxfev,
                     diag_.data(), cfg_.mode, cfg_.factor, /*nprint=*/1, &nfev, &njev, r_.data(),
                     static_cast<int>(r_.size()), qtf_.data(), wa, wa + n, wa + 2 * n, wa + 3 * n);

    double norm = P_.finish(z_.data(), x, rep);
    // One trial point per iteration, after the evaluation at the start point.
    rep.iterations = std::max(0, nfev - 1);
    // Each Jacobian evaluation is QR-factorised; the steps between reuse rank-one-updated factors.
    rep.linear_solves = njev;
    std::string lib = "hybrj info " + std::to_string(info) + ": " + describe(info, maxfev);
    // hybrj's info: 0 improper input, 2 maxfev calls, 3 xtol too small, 4 and 5 no progress;
    // negative: ours (kSolved ... kIterationCap).
    const Termination why_not = std::isnan(norm) || info == kResidualNotFinite || info == kJacobianNotFinite
                                    ? Termination::InvalidValue
                                : info == kIterationCap ? Termination::MaxIterations
                                : info == 0             ? Termination::InvalidInput
                                : info == 2      ? Termination::MaxEvaluations
                                : info >= 3      ? Termination::Stagnation
                                                 : Termination::NoConvergence;
    rep.conclude(why_not, rep.converged ? P_.describe_success(norm, P_.solved() ? "stopped once solved" : lib)
                                        : P_.describe_failure(norm, false, lib));
    return rep;
  }

 private:
  // iflag 1: residual, 2: Jacobian (dense, column-major), 0: start of an iteration (nprint = 1).
  static int fcn(void* p, int n, const double* z, double* fvec, double* fjac, int ldfjac, int iflag) {
    auto* s = static_cast<MinpackSolver*>(p);
    if (iflag == 0) return s->trials_ - 1 >= s->cfg_.max_iterations ? kIterationCap : 0;
    if (iflag == 1) {
      ++s->trials_;
      const double* r = s->P_.residual(z);
      // Not finite: hybrj would fold the NaNs into its Broyden update and lose its factors.
      if (!r) return kResidualNotFinite;
      std::copy(r, r + n, fvec);
      return s->P_.solved() ? kSolved : 0;
    }
    const double* J = s->P_.jacobian(z);
    if (!J) return kJacobianNotFinite;
    const SparsityPattern& pat = s->P_.pattern();
    for (int j = 0; j < n; ++j) std::fill(fjac + static_cast<size_t>(j) * ldfjac, fjac + static_cast<size_t>(j) * ldfjac + n, 0.0);
    for (int i = 0; i < n; ++i)
      for (int k = pat.row_ptr[i]; k < pat.row_ptr[i + 1]; ++k)
        fjac[i + static_cast<size_t>(pat.col[k]) * ldfjac] += J[k];
    return 0;
  }

  std::string describe(int info, int maxfev) const {
    switch (info) {
      case 0: return "improper input parameters";
      case 1: return "relative error between two consecutive iterates is at most xtol";
      case 2: return "number of residual evaluations reached maxfev (" + std::to_string(maxfev) + ")";
      case 3: return "xtol is too small, no further improvement in x is possible";
      case 4: return "not making good progress, as measured by the last five Jacobian evaluations";
      case 5: return "not making good progress, as measured by the last ten iterations";
      case kSolved: return "stopped once solved";
      case kResidualNotFinite: return "residual not finite at a trial point (hybrj has no bounds and cannot step back)";
      case kJacobianNotFinite: return "Jacobian not finite";
      case kIterationCap: return "max_iterations (" + std::to_string(cfg_.max_iterations) + ") reached";
      default: return "unknown";
    }
  }

  MinpackConfig cfg_;
  scaled::ScaledSystem P_;
  std::vector<double> z_, fvec_, fjac_, r_, qtf_, wa_, diag_;
  int trials_ = 0;  // residual evaluations requested by hybrj in this solve, the start point included
};

}  // namespace

std::vector<BackendInfo> minpack_backends() {
  BackendInfo b;
  b.name = "minpack-hybrj";
  b.kind = BackendKind::Algebraic;
  b.summary = "MINPACK hybrj (cminpack): Powell hybrid dogleg with exact Jacobian and Broyden updates, as scipy fsolve; no bounds";
  b.options = {
      scaled::tolerance_doc(),
      integer_option("max_iterations", "50", at_least(1),
                     "cap on hybrj iterations (one trial residual each; enforced from the callback)"),
      integer_option("maxfev", "0", at_least(0),
                     "hybrj maxfev, cap on residual evaluations; 0 means 100 (n + 1) as in hybrj1"),
      real_option("xtol", "1e-10", nonnegative(),
                  "hybrj xtol: stop when the trust region is below xtol times the scaled |z|"),
      integer_option("mode", "2", between(1, 2),
                     "hybrj diag mode: 2 = unit diag in the model-scaled unknowns (the model's typical scales); "
                     "1 = hybrj's automatic scaling from Jacobian column norms (scipy fsolve's default)"),
      real_option("factor", "100", positive(),
                  "hybrj initial step bound factor (times the scaled |z|, or itself if z = 0)"),
  };
  const std::vector<OptionDoc> docs = b.options;
  b.make = [docs](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
    const OptionValues opts("minpack-hybrj", docs, m);
    MinpackConfig c;
    c.tolerance = opts.real("tolerance");
    c.max_iterations = opts.integer("max_iterations");
    c.maxfev = opts.integer("maxfev");
    c.xtol = opts.real("xtol");
    c.mode = opts.integer("mode");
    c.factor = opts.real("factor");
    return std::make_unique<MinpackSolver>(std::move(c));
  };
  return {b};
}

}  // namespace lpesim::solvers
