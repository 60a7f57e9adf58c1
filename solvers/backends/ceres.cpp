// ceres-lm and ceres-dogleg: Ceres Solver's trust-region least-squares minimisers applied to
// min 0.5 |r(z)|^2, with the exact sparse Jacobian of the model.
//
// One residual block per equation, one size-1 parameter block per unknown, each residual block
// tied to the unknowns of its row of the sparsity pattern: that is what makes Ceres see (and
// SPARSE_NORMAL_CHOLESKY exploit) the model's sparsity. One dense block would hide it. The
// model evaluates all residuals at once, so an EvaluationCallback evaluates the whole system
// once per point and the cost functions only hand out their row.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/scaled_system.hpp"

namespace lpesim::solvers {
namespace {

struct CeresConfig {
  std::string name;
  double tolerance = 1e-8;
  ceres::Solver::Options options;
  std::string fallback_note;  // non-empty if the requested linear solver was unavailable
};

class CeresSolver final : public AlgebraicSolver {
 public:
  explicit CeresSolver(CeresConfig cfg) : cfg_(std::move(cfg)), context_(ceres::Context::Create()) {
    prepare_.s = this;
    stop_.P = &P_;
    cfg_.options.callbacks.push_back(&stop_);
  }
  ~CeresSolver() override {
    problem_.reset();  // before the cost functions, context and callback it points to
    delete context_;
  }
  CeresSolver(const CeresSolver&) = delete;
  CeresSolver& operator=(const CeresSolver&) = delete;

  std::string name() const override { return cfg_.name; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    SolveReport rep;
    bool rebuilt = false;
    const double* z0 = nullptr;
    if (scaled::begin_solve(P_, system, x, cfg_.tolerance, rep, rebuilt, z0)) return note(rep);
    if (rebuilt || !problem_) build();

    std::copy(z0, z0 + P_.n(), z_.begin());
    eval_ok_ = false;
    ceres::Solver::Summary summary;
    ceres::Solve(cfg_.options, problem_.get(), &summary);

    double norm = P_.finish(z_.data(), x, rep);
    // Ceres counts iteration 0 (the start point) as a successful step.
    rep.iterations = std::max(0, summary.num_successful_steps + summary.num_unsuccessful_steps - 1);
    rep.linear_solves = std::max(0, summary.num_linear_solves);
    std::string lib = std::string(ceres::TerminationTypeToString(summary.termination_type)) + ": " + summary.message;
    if (rep.converged) {
      // Ceres' own words (USER_SUCCESS) say nothing when we stopped it.
      rep.conclude(Termination::Converged, P_.describe_success(norm, P_.solved() ? "stopped once solved" : lib));
    } else if (summary.termination_type == ceres::NO_CONVERGENCE) {
      rep.conclude(std::isnan(norm) ? Termination::InvalidValue : Termination::MaxIterations,
                   P_.describe_failure(norm, false, "max_iterations (" + std::to_string(cfg_.options.max_num_iterations) +
                                                        ") reached; " + lib));
    } else {
      // CONVERGENCE short of our tolerance: a local minimum of |r|^2; USER_FAILURE: our
      // evaluation refused a non-finite point; FAILURE: Ceres' own (a linear solver).
      const auto tt = summary.termination_type;
      rep.conclude(std::isnan(norm) || tt == ceres::USER_FAILURE ? Termination::InvalidValue
                   : tt == ceres::CONVERGENCE                    ? Termination::NoConvergence
                                                                 : Termination::LibraryError,
                   P_.describe_failure(norm, tt == ceres::CONVERGENCE, lib));
    }
    return note(rep);
  }

 private:
  // The shared evaluation: Ceres has copied the point into z_ (our parameter blocks) before
  // calling this. Once a solution is captured, Ceres still asks for the Jacobian there (it
  // accepted the step): it gets zeros rather than a model Jacobian nobody will use, and
  // StopWhenSolved ends the solve right after. (Failing that evaluation would stop Ceres too,
  // but it then logs an error line on every solve.) Any other point after the solution fails,
  // which Ceres treats, silently, as an invalid step.
  struct Prepare final : ceres::EvaluationCallback {
    CeresSolver* s = nullptr;
    void PrepareForEvaluation(bool jacobians, bool /*new_point*/) override {
      s->r_ = s->j_ = nullptr;
      s->eval_ok_ = s->zero_j_ = false;
      if (s->P_.solved() && !s->P_.is_solution(s->z_.data())) return;
      s->r_ = s->P_.residual(s->z_.data());
      if (!s->r_) return;
      if (jacobians) {
        if (s->P_.solved()) {
          s->zero_j_ = true;
        } else {
          s->j_ = s->P_.jacobian(s->z_.data());
          if (!s->j_) return;
        }
      }
      s->eval_ok_ = true;
    }
  };

  // Ends the solve at the end of the iteration in which a solution was captured: Ceres' own
  // tests know nothing of our max-norm tolerance.
  struct StopWhenSolved final : ceres::IterationCallback {
    const scaled::ScaledSystem* P = nullptr;
    ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
      return P->solved() ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
    }
  };

  // Residual row `row`. block_of[k - first] is the parameter block (among this row's) that
  // pattern entry k belongs to; duplicate columns in the pattern are summed, because Ceres
  // refuses a residual block that names a parameter block twice.
  class EquationCost final : public ceres::CostFunction {
   public:
    EquationCost(const CeresSolver* s, int row, int first, std::vector<int> block_of, int nblocks)
        : s_(s), row_(row), first_(first), block_of_(std::move(block_of)) {
      set_num_residuals(1);
      mutable_parameter_block_sizes()->assign(nblocks, 1);
    }
    bool Evaluate(double const* const* /*parameters*/, double* residuals, double** jacobians) const override {
      if (!s_->eval_ok_) return false;
      residuals[0] = s_->r_[row_];
      if (jacobians) {
        const int nb = static_cast<int>(parameter_block_sizes().size());
        for (int b = 0; b < nb; ++b)
          if (jacobians[b]) jacobians[b][0] = 0.0;
        if (s_->zero_j_) return true;
        if (!s_->j_) return false;
        for (size_t e = 0; e < block_of_.size(); ++e) {
          double* jb = jacobians[block_of_[e]];
          if (jb) jb[0] += s_->j_[first_ + static_cast<int>(e)];
        }
      }
      return true;
    }

   private:
    const CeresSolver* s_;
    int row_, first_;
    std::vector<int> block_of_;
  };

  void build() {
    problem_.reset();
    costs_.clear();
    const int n = P_.n();
    const SparsityPattern& p = P_.pattern();
    z_.assign(n, 0.0);  // not resized until the next build: Ceres keeps pointers into it

    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.evaluation_callback = &prepare_;
    po.context = context_;
    problem_ = std::make_unique<ceres::Problem>(po);

    std::vector<double*> blocks;
    for (int i = 0; i < n; ++i) {
      blocks.clear();
      std::vector<int> block_of;
      for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) {
        double* b = &z_[p.col[k]];
        auto it = std::find(blocks.begin(), blocks.end(), b);
        block_of.push_back(static_cast<int>(it - blocks.begin()));
        if (it == blocks.end()) blocks.push_back(b);
      }
      // An equation that depends on nothing still needs a parameter block in Ceres.
      if (blocks.empty()) blocks.push_back(&z_[std::min(i, n - 1)]);
      costs_.push_back(std::make_unique<EquationCost>(this, i, p.row_ptr[i], std::move(block_of),
                                                      static_cast<int>(blocks.size())));
      problem_->AddResidualBlock(costs_.back().get(), nullptr, blocks.data(), static_cast<int>(blocks.size()));
    }
    const std::vector<double>& lz = P_.lower_z();
    const std::vector<double>& uz = P_.upper_z();
    for (int j = 0; j < n; ++j) {
      if (!problem_->HasParameterBlock(&z_[j])) continue;
      if (std::isfinite(lz[j])) problem_->SetParameterLowerBound(&z_[j], 0, lz[j]);
      if (std::isfinite(uz[j])) problem_->SetParameterUpperBound(&z_[j], 0, uz[j]);
    }
  }

  SolveReport& note(SolveReport& rep) const {
    if (!cfg_.fallback_note.empty()) rep.reason += " [" + cfg_.fallback_note + "]";
    return rep;
  }

  CeresConfig cfg_;
  ceres::Context* context_;  // owned; reused so that Ceres does not create one per Solve
  scaled::ScaledSystem P_;
  Prepare prepare_;
  StopWhenSolved stop_;
  std::vector<double> z_;
  std::vector<std::unique_ptr<EquationCost>> costs_;
  std::unique_ptr<ceres::Problem> problem_;
  const double* r_ = nullptr;
  const double* j_ = nullptr;
  bool eval_ok_ = false, zero_j_ = false;
};

// Ceres' names of its linear solvers (ceres::StringToLinearSolverType, either case); which of
// them this build and the method accept is Options::IsValid's to say, in make.
OptionDoc linear_solver_doc() {
  OptionDoc d = choice_option(
      "linear_solver", "sparse_normal_cholesky",
      {"dense_normal_cholesky", "dense_qr", "sparse_normal_cholesky", "dense_schur", "sparse_schur", "iterative_schur",
       "cgnr"},
      "Ceres linear solver (a Ceres name: sparse_normal_cholesky, dense_qr, dense_normal_cholesky, ...); "
      "the default falls back to dense_qr, noted in every reason, if this Ceres build has no sparse library; "
      "an explicit choice Ceres rejects for this method is an option error");
  d.ignore_case = true;
  return d;
}

std::vector<OptionDoc> ceres_docs(bool dogleg) {
  std::vector<OptionDoc> d = {
      scaled::tolerance_doc(),
      integer_option("max_iterations", "50", at_least(1),
                     "cap on trust-region iterations per solve (Ceres max_num_iterations; 50 is Ceres' default, "
                     "kept as ours). A sweep may choose a larger cap: Levenberg-Marquardt needs a few hundred at "
                     "the engine's first hard step"),
      linear_solver_doc(),
      real_option("function_tolerance", "1e-14", nonnegative(),
                  "Ceres relative cost-change stop; tight so that `tolerance` decides"),
      real_option("gradient_tolerance", "1e-14", nonnegative(),
                  "Ceres projected-gradient max-norm stop; tight so that `tolerance` decides"),
      real_option("parameter_tolerance", "1e-14", nonnegative(),
                  "Ceres relative step stop; tight so that `tolerance` decides"),
      // Ceres' own upper limit is max_trust_region_radius (1e16 by default), checked in make.
      real_option("initial_trust_region_radius", "1e4", positive(), "initial trust-region radius, in scaled unknowns"),
      bool_option("use_nonmonotonic_steps", "false",
                  "Ceres use_nonmonotonic_steps (Ceres' default false): also accept a step that raises the cost, as "
                  "long as it improves on a reference cost over the last max_consecutive_nonmonotonic_steps steps "
                  "(Conn, Gould & Toint's nonmonotonic trust region); it can get along a narrow curved valley where "
                  "a descent method crawls. Ceres still returns the point of least cost it saw"),
      // Ceres checks the window only when nonmonotonic steps are on; a window of 0 is an error
      // here either way, so that a value that would be refused later is refused now.
      integer_option("max_consecutive_nonmonotonic_steps", "5", at_least(1),
                     "Ceres max_consecutive_nonmonotonic_steps (Ceres' default 5): the window of the nonmonotonic "
                     "step acceptance, >= 1; has an effect only with use_nonmonotonic_steps = true"),
      bool_option("jacobi_scaling", "true",
                  "Ceres jacobi_scaling (Ceres' default true): multiply each Jacobian column by 1 / (1 + its norm at "
                  "the start point) for the whole solve, to condition the linear solves. Ceres' LM damping and "
                  "dogleg region are normalised by the column norms either way, so with a direct linear solver "
                  "this mostly changes rounding; false leaves only the adapter's scaling by variable_scales"),
  };
  if (dogleg) {
    OptionDoc t = choice_option("dogleg_type", "traditional_dogleg", {"traditional_dogleg", "subspace_dogleg"},
                                "traditional_dogleg or subspace_dogleg");
    t.ignore_case = true;  // Ceres' StringToDoglegType takes either case
    d.push_back(t);
  }
  return d;
}

BackendInfo ceres_info(bool dogleg) {
  BackendInfo b;
  b.name = dogleg ? "ceres-dogleg" : "ceres-lm";
  b.kind = BackendKind::Algebraic;
  b.summary = dogleg ? "Ceres Solver trust-region dogleg on 0.5|r|^2, exact sparse Jacobian, bounds respected"
                     : "Ceres Solver Levenberg-Marquardt on 0.5|r|^2, exact sparse Jacobian, bounds respected";
  b.options = ceres_docs(dogleg);
  const std::string name = b.name;
  const std::vector<OptionDoc> docs = b.options;
  b.make = [name, docs, dogleg](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
    const OptionValues opts(name, docs, m);
    CeresConfig c;
    c.name = name;
    c.tolerance = opts.real("tolerance");
    ceres::Solver::Options& o = c.options;
    o.minimizer_type = ceres::TRUST_REGION;
    o.trust_region_strategy_type = dogleg ? ceres::DOGLEG : ceres::LEVENBERG_MARQUARDT;
    if (dogleg) {
      const std::string t = opts.text("dogleg_type");
      if (!ceres::StringToDoglegType(t, &o.dogleg_type)) throw opts.error("dogleg_type", "must be a Ceres dogleg type");
    }
    o.max_num_iterations = opts.integer("max_iterations");
    o.function_tolerance = opts.real("function_tolerance");
    o.gradient_tolerance = opts.real("gradient_tolerance");
    o.parameter_tolerance = opts.real("parameter_tolerance");
    o.initial_trust_region_radius = opts.real("initial_trust_region_radius");
    o.use_nonmonotonic_steps = opts.flag("use_nonmonotonic_steps");
    o.max_consecutive_nonmonotonic_steps = opts.integer("max_consecutive_nonmonotonic_steps");
    o.jacobi_scaling = opts.flag("jacobi_scaling");
    o.logging_type = ceres::SILENT;
    o.minimizer_progress_to_stdout = false;
    o.num_threads = 1;
    const std::string ls = opts.text("linear_solver");
    if (!ceres::StringToLinearSolverType(ls, &o.linear_solver_type))
      throw opts.error("linear_solver", "must be a Ceres linear solver type");
    if (o.initial_trust_region_radius > o.max_trust_region_radius)
      throw opts.error("initial_trust_region_radius", "must not exceed Ceres' max_trust_region_radius (" + scaled::sci2(o.max_trust_region_radius) + ")");
    std::string why;
    if (!o.IsValid(&why)) {
      if (opts.given("linear_solver")) throw opts.error("linear_solver", "must be one Ceres accepts for this method (Options::IsValid: " + why + ")");
      ceres::LinearSolverType wanted = o.linear_solver_type;
      o.linear_solver_type = ceres::DENSE_QR;
      std::string why2;
      if (!o.IsValid(&why2)) throw OptionError("solver '" + name + "': invalid Ceres options: " + why2);
      c.fallback_note = std::string("DENSE_QR: ") + ceres::LinearSolverTypeToString(wanted) + " unavailable: " + why;
    }
    return std::make_unique<CeresSolver>(std::move(c));
  };
  return b;
}

}  // namespace

std::vector<BackendInfo> ceres_backends() { return {ceres_info(false), ceres_info(true)}; }

}  // namespace lpesim::solvers
