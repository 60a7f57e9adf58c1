// The `broyden` back end.
//
// "Good" Broyden on the inverse, in product form (Kelley, Iterative Methods for Linear
// and Nonlinear Equations, ch. 7): H_k = (I + w_{k-1} s_{k-1}^T) ... (I + w_0 s_0^T) J0^{-1},
// w = (s - H y) / (s^T H y), with J0^{-1} applied through the sparse LU of an exact Jacobian. No
// dense matrix is formed: one application costs one sparse triangular solve plus 4 m n flops for
// m stored updates, and each iteration needs only one application (H_k y = H_k r_new + d_k; under
// natural, H_k r_new = -dxbar of the accepted trial, so the update costs no solve at all).
// Damped by the line search of line_search.hpp, with Jacobian restarts.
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
namespace {

using namespace nwt;

struct BroydenConfig {
  SparseJacobianLU::Method lu = SparseJacobianLU::Method::Klu;
  double tolerance = 1e-8;
  int max_iterations = 50;
  LineSearchOptions ls;
  bool jacobian_on_failure = true;
  bool reuse_jacobian_across_solves = false;
  int max_updates = 30;
};

class BroydenSolver final : public AlgebraicSolver {
 public:
  explicit BroydenSolver(BroydenConfig c) : c_(c), lu_(c.lu) {}
  std::string name() const override { return "broyden"; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    const auto t0 = Clock::now();
    auto bound = P_.bind(system);
    if (bound == ScaledSystem::Bind::Invalid) return invalid_system(P_.error());
    const int n = P_.n();
    if (bound == ScaledSystem::Bind::Rebuilt) {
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
        if (!scaled::all_finite(d_.data(), n)) {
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
                                return scaled::all_finite(out, n);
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
        // The step taken: lambda d, or where the bounds cut it (project), the projected difference,
        // so that the update's secant condition holds for the step the iteration made.
        for (int i = 0; i < n; ++i) {
          s_[i] = ls.lambda * d_[i];
          if (zt_[i] != z_[i] + s_[i]) s_[i] = zt_[i] - z_[i];
        }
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
  ScaledSystem P_;
  SparseJacobianLU lu_;
  bool have_lu_ = false;
  int m_ = 0, nsolve_ = 0;
  std::vector<double> W_, S_;
  NaturalHistory hist_;
  NonmonotoneState nm_;
  std::vector<double> z_, r_, d_, zt_, rt_, q_, hy_, s_, jv_, dxbar_;
};

std::vector<OptionDoc> broyden_docs() {
  std::vector<OptionDoc> d = newton_docs();
  d.push_back(sparse_lu_option_doc());
  d.push_back(bool_option("jacobian_on_failure", "true",
                           "when the damping fails (or the step is not finite) with an updated matrix, recompute the "
                           "exact Jacobian at the current point and retry"));
  d.push_back(bool_option("reuse_jacobian_across_solves", "false",
                          "true: start a solve from the factorised Jacobian and the rank-one updates left by the "
                          "previous solve; false: exact Jacobian at the start of every solve"));
  d.push_back(integer_option("max_updates", "30", at_least(1),
                             "rank-one updates stored (2 vectors each) before the Jacobian is recomputed at the "
                             "current point"));
  return d;
}

}  // namespace

BackendInfo broyden_backend() {
  BackendInfo b;
  b.name = "broyden";
  b.kind = BackendKind::Algebraic;
  b.summary =
      "good Broyden on the inverse (product form over a sparse LU of an exact Jacobian), natural monotonicity "
      "test with the current inverse (or Armijo, nonmonotone GLL, or full steps), Jacobian restarts";
  b.options = broyden_docs();
  b.make = [docs = b.options](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
    const OptionValues o("broyden", docs, m);
    BroydenConfig c;
    c.tolerance = o.real("tolerance");
    c.max_iterations = o.integer("max_iterations");
    c.ls = read_line_search(o);
    c.lu = sparse_lu_method(o);
    c.jacobian_on_failure = o.flag("jacobian_on_failure");
    c.reuse_jacobian_across_solves = o.flag("reuse_jacobian_across_solves");
    c.max_updates = o.integer("max_updates");
    return std::make_unique<BroydenSolver>(c);
  };
  return b;
}

}  // namespace lpesim::solvers
