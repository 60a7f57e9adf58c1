// The `newton` back end: Newton's method with an exact Jacobian every iteration, factorised by
// KLU or Eigen::SparseLU (SparseJacobianLU, sparse_lu.hpp), damped by the line search of
// line_search.hpp. Its registry entry lists broyden (broyden.cpp) after it.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/line_search.hpp"
#include "solvers/backends/scaled_system.hpp"
#include "solvers/backends/sparse_lu.hpp"

namespace lpesim::solvers {

BackendInfo broyden_backend();  // broyden.cpp

namespace {

using namespace nwt;

struct NewtonConfig {
  SparseJacobianLU::Method lu = SparseJacobianLU::Method::Klu;
  double tolerance = 1e-8;
  int max_iterations = 50;
  LineSearchOptions ls;
};

class NewtonSolver final : public AlgebraicSolver {
 public:
  explicit NewtonSolver(NewtonConfig c) : c_(c), lu_(c.lu) {}
  std::string name() const override { return "newton"; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    const auto t0 = Clock::now();
    auto bound = P_.bind(system);
    if (bound == ScaledSystem::Bind::Invalid) return invalid_system(P_.error());
    const int n = P_.n();
    if (bound == ScaledSystem::Bind::Rebuilt) {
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
        if (!scaled::all_finite(d_.data(), n)) {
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
                                return scaled::all_finite(out, n);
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
  ScaledSystem P_;
  SparseJacobianLU lu_;
  NaturalHistory hist_;
  NonmonotoneState nm_;
  std::vector<double> z_, r_, d_, zt_, rt_, negr_, jv_, dxbar_;
};

}  // namespace

std::vector<BackendInfo> newton_backends() {
  std::vector<BackendInfo> v;
  {
    BackendInfo b;
    b.name = "newton";
    b.kind = BackendKind::Algebraic;
    b.summary =
        "Newton, exact Jacobian every iteration, sparse LU (KLU refactorisations, or Eigen SparseLU), damped by Deuflhard's natural monotonicity test "
        "(or Armijo or nonmonotone GLL backtracking, or full steps)";
    b.options = newton_docs();
    b.options.push_back(sparse_lu_option_doc());
    b.make = [docs = b.options](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
      const OptionValues o("newton", docs, m);
      NewtonConfig c;
      c.tolerance = o.real("tolerance");
      c.max_iterations = o.integer("max_iterations");
      c.ls = read_line_search(o);
      c.lu = sparse_lu_method(o);
      return std::make_unique<NewtonSolver>(c);
    };
    v.push_back(std::move(b));
  }
  v.push_back(broyden_backend());
  return v;
}

}  // namespace lpesim::solvers
