// The `ptc` back end: pseudo-transient continuation with switched evolution relaxation (SER),
// written here on the sparse LU of sparse_lu.hpp.
//
// C. T. Kelley and D. E. Keyes, "Convergence analysis of pseudo-transient continuation", SIAM J.
// Numer. Anal. 35 (1998) 508-523; the method PETSc's TS offers as TSPSEUDO (posindep.c). Each
// iteration is one linearly implicit Euler step of the pseudo-time flow dz/dtau = -r(z) in the
// scaled unknowns z = x / variable_scales():
//
//   (I / dtau_k + J(z_k)) d_k = -r(z_k),   z_{k+1} = z_k + d_k,
//   dtau_{k+1} = min(dtau_max, dtau_k * dtau_increment * |r(z_k)|_2 / |r(z_{k+1})|_2)   (SER)
//
// J = dr/dz. While |r| is large, dtau is small and the step is a short, cautious move along the
// flow (d ~ -dtau r, the identity dominating the near-singular rows of J); as |r| falls dtau grows
// by the ratio of successive residual norms, and with dtau_max = inf (the default) the iteration
// becomes Newton's, with its local quadratic convergence (Kelley & Keyes' local analysis). There is
// no line search and no monotonicity test: every step with a finite residual is taken, a growth
// of |r| shrinks the next dtau by the same factor. dtau_increment = 1 is Kelley & Keyes' SER;
// PETSc's TSPseudoTimeStepDefault multiplies by 1.1 (-ts_pseudo_increment).
//
// The initial dtau0: by default ("auto") 1 / |r(z_0)|_2, so that the first step in the small-dtau
// limit, d ~ -dtau0 r(z_0), has |d|_2 ~ 1, i.e. moves the scaled unknowns by about their typical
// size (a larger step is not cautious, a much smaller one only wastes iterations, since SER grows
// dtau only by the factor |r| falls). A guess with a small residual (a warm start in a time loop)
// thus starts almost at Newton, and a poor guess with a large residual starts cautious. A
// positive number sets dtau0 directly.
//
// Why the identity in z, i.e. the mass matrix diag(1 / variable_scales()) in the physical x:
// the pseudo-time term (z_{k+1} - z_k) / dtau penalises each unknown's change relative to its
// typical size, the same for every unknown, as a trust region in z would; in x the identity
// would weigh a change of 1 Pa like a change of 1 kg/s, and 1/dtau would swamp the flow rows and
// vanish against the pressure rows. The equations are already scaled by the model (O(1)), so
// I / dtau and J are comparable in size. What the identity also does, and a caveat: it pairs
// equation i with unknown i, and the flow dz/dtau = -r(z) settles at a root only if that root is
// a stable equilibrium (the eigenvalues of J at the root with positive real part, Kelley & Keyes'
// assumption). For a residual whose order and signs are arbitrary, as an engine model's are,
// nothing guarantees it: while dtau is small PTC may then move away from the root, |r| grows,
// SER shrinks dtau further and the iteration stalls. The diagonal 1/dtau is added to the matrix
// built with every diagonal entry present (explicit zeros where the model's pattern has none).
//
// A trial whose linear solve fails (factorisation failure, non-finite step) or whose residual is
// not finite is rejected: dtau is divided by 10 (from dtau = inf it becomes the auto value
// 1 / |r(z_k)|_2) and the step is retried with the same Jacobian, up to 10 times per iteration.
// iterations counts accepted steps; linear_solves every trial's solve.
#include <chrono>
#include <cmath>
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

constexpr int kMaxRetries = 10;  // rejected trials per iteration before the solve gives up

double norm2(const std::vector<double>& v) {
  double s = 0.0;
  for (double a : v) s += a * a;
  return std::sqrt(s);
}

struct PtcConfig {
  SparseJacobianLU::Method lu = SparseJacobianLU::Method::Eigen;
  double tolerance = 1e-8;
  int max_iterations = 100;
  bool auto_dtau0 = true;
  double dtau0 = 0.0;  // when !auto_dtau0
  double dtau_max = std::numeric_limits<double>::infinity();
  double increment = 1.0;
};

class PtcSolver final : public AlgebraicSolver {
 public:
  explicit PtcSolver(PtcConfig c) : c_(c), lu_(c.lu) {}
  std::string name() const override { return "ptc"; }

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
      for (auto* v : {&z_, &r_, &d_, &zt_, &rt_, &negr_}) v->assign(n, 0.0);
      jv_.assign(P_.nnz(), 0.0);
      lu_.build(P_.pattern(), /*with_diagonal=*/true);
    }
    P_.reset_counters();
    P_.to_z(x, z_.data());

    int it = 0, nsolve = 0, rejected = 0;
    double dtau = 0.0, dtau_first = 0.0, dtau_last = 0.0;
    std::string why;
    Termination term = Termination::NoConvergence;
    if (!P_.residual(z_.data(), r_.data())) {
      term = Termination::InvalidValue, why = "residual not finite at the initial guess";
    } else {
      double nr = norm2(r_);
      dtau = std::min(c_.dtau_max, c_.auto_dtau0 ? 1.0 / nr : c_.dtau0);  // 1/0 = inf: converged below
      dtau_first = dtau;
      for (;;) {
        const double rn = max_norm(r_.data(), n);
        if (rn <= c_.tolerance) {
          why = "|r|max " + sci(rn) + " <= tolerance " + sci(c_.tolerance) + " after " + std::to_string(it) +
                " iterations";
          break;
        }
        if (it >= c_.max_iterations) {
          term = Termination::MaxIterations, why = "max_iterations (" + std::to_string(c_.max_iterations) + ") reached with |r|max " + sci(rn);
          break;
        }
        const std::string at = " at iteration " + std::to_string(it + 1);
        if (!P_.jacobian(z_.data(), jv_.data())) {
          term = Termination::InvalidValue, why = "Jacobian not finite" + at;
          break;
        }
        for (int i = 0; i < n; ++i) negr_[i] = -r_[i];
        bool accepted = false;
        std::string trial_why;
        for (int retry = 0; retry <= kMaxRetries; ++retry) {
          if (retry > 0) {
            ++rejected;
            dtau = std::isinf(dtau) ? 1.0 / nr : dtau / 10.0;
          }
          const double shift = std::isinf(dtau) ? 0.0 : 1.0 / dtau;
          std::string lu_why;
          if (!lu_.factorize(jv_.data(), shift, lu_why)) {
            trial_why = "factorisation of I/dtau + J failed (" + lu_why + ")";
            continue;
          }
          lu_.solve(negr_.data(), d_.data());
          ++nsolve;
          if (!scaled::all_finite(d_.data(), n)) {
            trial_why = "step not finite (I/dtau + J numerically singular)";
            continue;
          }
          for (int i = 0; i < n; ++i) zt_[i] = z_[i] + d_[i];
          P_.project(zt_.data());  // the bounds, in scaled units (scaled_system.hpp)
          if (!P_.residual(zt_.data(), rt_.data())) {
            trial_why = "residual not finite after the step";
            continue;
          }
          accepted = true;
          break;
        }
        if (!accepted) {
          term = Termination::Stagnation, why = trial_why + at + " with dtau = " + sci(dtau) + " after " + std::to_string(kMaxRetries) +
                " reductions of dtau by 10; |r|max " + sci(rn);
          break;
        }
        ++it;
        const double nr_new = norm2(rt_);
        dtau_last = dtau;
        dtau = std::min(c_.dtau_max, dtau * c_.increment * (nr / nr_new));  // inf for nr_new = 0
        nr = nr_new;
        std::swap(z_, zt_);
        std::swap(r_, rt_);
      }
    }
    scaled::finish_report(P_, z_.data(), x, c_.tolerance, t0, rep);
    rep.iterations = it;
    rep.linear_solves = nsolve;
    rep.conclude(term, why + " (dtau0 " + sci(dtau_first) + ", last dtau " + sci(dtau_last) +
                           (rejected ? ", " + std::to_string(rejected) + " rejected trials" : std::string()) + ")");
    return rep;
  }

 private:
  PtcConfig c_;
  ScaledSystem P_;
  SparseJacobianLU lu_;
  std::vector<double> z_, r_, d_, zt_, rt_, negr_, jv_;
};

OptionDoc dtau0_doc() {
  OptionDoc d = real_option(
      "dtau0", "auto", positive(),
      "initial pseudo-time step in scaled unknowns: auto = 1 / |r(z0)|_2 (the first step then moves z by about 1 "
      "in the small-dtau limit, and a nearly converged guess starts almost at Newton), or a positive number");
  d.words = {"auto"};
  return d;
}

std::vector<OptionDoc> ptc_docs() {
  return {
      scaled::tolerance_doc(),
      integer_option("max_iterations", "100", at_least(1), "cap on pseudo-time steps (accepted iterations) per solve"),
      dtau0_doc(),
      real_option("dtau_max", "inf", {0.0, std::numeric_limits<double>::infinity(), true, false},
                  "cap on the pseudo-time step; inf lets PTC become Newton as |r| falls"),
      real_option("dtau_increment", "1", at_least(1.0),
                  "factor >= 1 on the SER update dtau_{k+1} = dtau_k * increment * |r_k|/|r_{k+1}| (1 = "
                  "Kelley-Keyes; PETSc's TSPSEUDO default is 1.1)"),
      // Eigen by default: the diagonal of J + I/dtau merges KLU's BTF blocks (a refactorisation
      // of the design-point matrix costs ~27 us instead of ~2 us without it), and as dtau grows
      // by orders of magnitude the old pivots fail the growth test, so KLU ends up factorising
      // afresh (~58 us) after a refused refactorisation, where Eigen's factorisation takes ~48 us
      // (Step/design/ptc: 153 us with klu, 122 us with eigen in one run, taskset -c 0).
      sparse_lu_option_doc("eigen"),
  };
}

}  // namespace

std::vector<BackendInfo> ptc_backends() {
  BackendInfo b;
  b.name = "ptc";
  b.kind = BackendKind::Algebraic;
  b.summary =
      "pseudo-transient continuation (Kelley-Keyes), (I/dtau + J) d = -r in scaled unknowns, SER time steps, "
      "sparse LU (Eigen SparseLU, or KLU); becomes Newton as dtau grows";
  b.options = ptc_docs();
  b.make = [docs = b.options](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
    const OptionValues o("ptc", docs, m);
    PtcConfig c;
    c.tolerance = o.real("tolerance");
    c.max_iterations = o.integer("max_iterations");
    c.auto_dtau0 = o.text("dtau0") == "auto";
    if (!c.auto_dtau0) c.dtau0 = o.real("dtau0");
    c.dtau_max = o.real("dtau_max");
    c.increment = o.real("dtau_increment");
    c.lu = sparse_lu_method(o);
    if (!c.auto_dtau0 && c.dtau0 > c.dtau_max) throw o.error("dtau0", "must not exceed dtau_max (" + o.text("dtau_max") + ")");
    return std::make_unique<PtcSolver>(c);
  };
  return {std::move(b)};
}

}  // namespace lpesim::solvers
