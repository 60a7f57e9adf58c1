// The `kinsol`, `kinsol-picard` and `kinsol-anderson` back ends: SUNDIALS KINSOL (6.x).
//
// All three run KINSOL in scaled unknowns z = x / variable_scales() with u_scale = 1, which is
// KINSOL's u_scale = 1 / variable_scale in x: the user guide asks for a u_scale that makes the
// scaled components of similar magnitude near the solution, which is what the model's typical
// values are for. f_scale is 1 (the residuals are already scaled per equation by the model), or,
// for `kinsol` with f_scale = jacobian, row equilibration at the initial guess of each solve.
// `kinsol` may also hand the sign conditions implied by the bounds to KINSetConstraints
// (constraints = bounds); KIN_PICARD and KIN_FP do not support constraints.
//
//  kinsol           Newton with the Jacobian from system.jacobian, modified Newton with the
//                   Jacobian reused for up to max_setup_calls iterations (KINSOL's default 10;
//                   1 gives exact Newton). KINSOL's own stopping test (max-norm of f_scale*F <=
//                   fnormtol) is ours, so fnormtol = tolerance (tolerance * min f_scale with
//                   f_scale = jacobian, which implies ours). Globalisation by the option
//                   strategy: linesearch = KIN_LINESEARCH as shipped (backtracking on
//                   0.5|f_scale F|^2 with KINSOL's alpha/beta conditions), none = KIN_NONE (full steps;
//                   KINSOL still halves a step whose residual is not finite). Full steps exist
//                   because a merit function on |F| can stall where the Newton iteration itself
//                   converges: the engine's start-up, where the linearisation overshoots the
//                   spouting velocity and |F| grows along the Newton direction.
//  kinsol-picard    KIN_PICARD with L = J(z0), the Jacobian at the initial guess of each solve,
//                   kept for the whole solve: the chord iteration z+ = z - J(z0)^{-1} r(z).
//  kinsol-anderson  KIN_FP with Anderson acceleration on G(z) = z - J0^{-1} r(z), J0 = J(z0) factorised
//                   once per solve by the same SUNLinSol. The identity-preconditioned G = z - r
//                   would be a strawman: the residuals are scaled per equation, not per unknown, so
//                   z - r does not even have consistent units of z. KIN_FP's own test is on the
//                   step |G(z) - z|, not on the residual, so the adapter tests the residual inside
//                   G and stops KINSOL there (by returning an unrecoverable error, the only way to
//                   end a KINSOL iteration from the user function).
//
// Library memory (SUNContext, KINSOL memory, vectors, matrix, linear solver) is created once per
// solver instance and rebuilt only when the system changes. The linear solver is wrapped in a
// small SUNLinearSolver decorator that counts setups and solves (KINSOL 6.4 does not report them
// for direct solvers) and that makes KINSOL's per-KINSol `linit` a no-op after the first: for KLU
// that call would force a new klu_analyze + klu_factor at every solve (every time step).
//
// KLU's later setups are klu_refactor, which keeps the pivot sequence of the last klu_factor.
// That is valid only while the same entries are nonzero: the declared pattern is the union over
// the model's modes, and when the model changes mode an entry that was a pivot can be an exact
// zero (klu_refactor then fails with KLU_SINGULAR on a matrix that is far from singular). So the
// adapter keeps the set of nonzero entries of the matrix it last factorised afresh (KluState),
// and forces a fresh analysis + factorisation (SUNLinSolInitialize on the KLU solver) when that
// set changes or the previous setup failed; a refactorisation that fails anyway (an old pivot
// that has become numerically zero with the same nonzeros) is redone fresh within the same setup,
// and only a fresh factorisation that fails is reported to KINSOL. Each KLU solve's
// reason ends with "[KLU: F fresh, R refactor]" (and ", T refactor failed, redone fresh").
#include <kinsol/kinsol.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/scaled_system.hpp"
#include "solvers/backends/sundials_handles.hpp"

namespace lpesim::solvers {
namespace {

using scaled::sci;
using scaled::ScaledSystem;
using Clock = std::chrono::steady_clock;

enum class Strategy { LineSearch, FullNewton, Picard, FixedPoint };

struct KinsolConfig {
  std::string name;
  Strategy strategy = Strategy::LineSearch;
  double tolerance = 1e-8;
  int max_iterations = 50;
  bool klu = true;
  long max_setup_calls = 10;
  int anderson_depth = 5;
  double damping = 1.0;
  bool fscale_jacobian = false;  // f_scale = jacobian (kinsol only)
  bool constraints = false;      // constraints = bounds (kinsol only)
};

// KINSetConstraints' code for one unknown from its bounds (in x; the scales are positive, so the
// signs carry over to z): 1 for u >= 0 where the lower bound is 0, 2 for u > 0 where it is
// positive, -1 / -2 likewise for an upper bound of 0 / below 0, 0 otherwise. KINSOL constrains
// signs only: a lower bound of 5 becomes u > 0, and a bound of -3 on either side cannot be said.
double constraint_code(const std::vector<double>& lo, const std::vector<double>& hi, int j) {
  const double l = j < static_cast<int>(lo.size()) ? lo[j] : -kNoBound;
  const double h = j < static_cast<int>(hi.size()) ? hi[j] : kNoBound;
  if (is_bound(l) && l == 0.0) return 1.0;
  if (is_bound(l) && l > 0.0) return 2.0;
  if (is_bound(h) && h == 0.0) return -1.0;
  if (is_bound(h) && h < 0.0) return -2.0;
  return 0.0;
}

// What a KINSol return flag means as a termination type.
Termination kin_termination(int flag) {
  switch (flag) {
    case KIN_MAXITER_REACHED: return Termination::MaxIterations;
    case KIN_LINESEARCH_NONCONV:
    case KIN_LINESEARCH_BCFAIL:
    case KIN_MXNEWT_5X_EXCEEDED:
    case KIN_STEP_LT_STPTOL: return Termination::Stagnation;
    case KIN_LSETUP_FAIL:
    case KIN_LSOLVE_FAIL:
    case KIN_LINSOLV_NO_RECOVERY: return Termination::SingularJacobian;
    case KIN_SYSFUNC_FAIL:
    case KIN_FIRST_SYSFUNC_ERR:
    case KIN_REPTD_SYSFUNC_ERR: return Termination::InvalidValue;
    case KIN_ILL_INPUT: return Termination::InvalidInput;
    default: return flag >= 0 ? Termination::NoConvergence : Termination::LibraryError;
  }
}

// KINGetReturnFlagName, completed: in 6.4 it answers "NONE" for the user-function flags.
std::string flag_name(long flag) {
  char* s = KINGetReturnFlagName(flag);
  std::string out = s ? s : "NONE";
  std::free(s);
  if (out != "NONE") return out;
  switch (flag) {
    case KIN_SYSFUNC_FAIL: return "KIN_SYSFUNC_FAIL";
    case KIN_FIRST_SYSFUNC_ERR: return "KIN_FIRST_SYSFUNC_ERR";
    case KIN_REPTD_SYSFUNC_ERR: return "KIN_REPTD_SYSFUNC_ERR";
    case KIN_VECTOROP_ERR: return "KIN_VECTOROP_ERR";
    case KIN_CONTEXT_ERR: return "KIN_CONTEXT_ERR";
    default: return "KINSOL flag " + std::to_string(flag);
  }
}

// ---- KLU factorisations that follow the nonzeros ---------------------------------------------
struct KluState {
  std::vector<unsigned char> live;  // entry k nonzero in the matrix last factorised afresh; empty: none yet
  bool failed = false;              // the last setup failed: KLU's numeric factors are not usable
  long fresh = 0, refactors = 0, retried = 0;  // this solve: klu_analyze + klu_factor, klu_refactor attempts,
                                               // failed refactorisations redone fresh
};

// SUNLinSolSetup of the KLU solver `inner` on the CSR matrix A, fresh or as a refactorisation
// (see the head of this file).
int klu_setup(KluState& k, SUNLinearSolver inner, SUNMatrix A) {
  const sunindextype rows = SUNSparseMatrix_NP(A);
  const sunindextype nnz = SUNSparseMatrix_IndexPointers(A)[rows];
  const double* v = SUNSparseMatrix_Data(A);
  bool same = !k.failed && static_cast<sunindextype>(k.live.size()) == nnz;
  for (sunindextype e = 0; same && e < nnz; ++e) same = (v[e] != 0.0) == (k.live[e] != 0);
  auto fresh = [&] {
    ++k.fresh;
    SUNLinSolInitialize(inner);  // KLU: the next setup is klu_analyze + klu_factor
    const int flag = SUNLinSolSetup(inner, A);
    if (flag == SUNLS_SUCCESS) {
      k.live.resize(nnz);
      for (sunindextype e = 0; e < nnz; ++e) k.live[e] = v[e] != 0.0;
    } else {
      k.live.clear();
    }
    return flag;
  };
  int flag;
  if (!same) {
    flag = fresh();
  } else {
    ++k.refactors;
    flag = SUNLinSolSetup(inner, A);
    if (flag != SUNLS_SUCCESS) {
      ++k.retried;
      flag = fresh();
    }
  }
  k.failed = flag != SUNLS_SUCCESS;
  return flag;
}

// ---- counting decorator around a direct SUNLinearSolver ------------------------------------
struct CountedContent {
  SUNLinearSolver inner = nullptr;
  long setups = 0, solves = 0;
  bool initialized = false, setup_failed = false;
  int last_setup_flag = SUNLS_SUCCESS;
  bool failed_this_solve = false;
  // KIN_PICARD calls the setup (and the Jacobian) at every iteration whatever
  // KINSetMaxSetupCalls says (llnl/sundials issue #120). With freeze, only the first setup of a
  // solve factorises; later ones keep the factors. KINSOL zeroes the matrix before each Jacobian
  // call, which KLU does not mind (its factors are its own) but the dense solver does (its LU
  // lives in the matrix), so the dense factors are kept aside and put back.
  bool freeze = false, dense = false, factor_this_solve = false;
  std::vector<double> dense_lu;
  KluState klu;  // KLU only
};

CountedContent* counted(SUNLinearSolver S) { return static_cast<CountedContent*>(S->content); }

SUNLinearSolver_Type counted_gettype(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID counted_getid(SUNLinearSolver S) { return SUNLinSolGetID(counted(S)->inner); }
int counted_initialize(SUNLinearSolver S) {
  CountedContent* c = counted(S);
  if (c->initialized) return SUNLS_SUCCESS;
  c->initialized = true;
  return SUNLinSolInitialize(c->inner);
}
int counted_setup(SUNLinearSolver S, SUNMatrix A) {
  CountedContent* c = counted(S);
  if (c->freeze && c->factor_this_solve) {
    if (c->dense) std::copy(c->dense_lu.begin(), c->dense_lu.end(), SUNDenseMatrix_Data(A));
    return SUNLS_SUCCESS;
  }
  ++c->setups;
  // The dense solver factorises afresh (with partial pivoting) at every setup.
  const int flag = c->dense ? SUNLinSolSetup(c->inner, A) : klu_setup(c->klu, c->inner, A);
  c->setup_failed = flag != SUNLS_SUCCESS;
  c->last_setup_flag = flag;
  c->failed_this_solve = c->failed_this_solve || c->setup_failed;
  if (flag == SUNLS_SUCCESS && c->freeze) {
    c->factor_this_solve = true;
    if (c->dense) {
      const double* d = SUNDenseMatrix_Data(A);
      c->dense_lu.assign(d, d + SUNDenseMatrix_LData(A));
    }
  }
  return flag;
}
int counted_solve(SUNLinearSolver S, SUNMatrix A, N_Vector x, N_Vector b, realtype tol) {
  CountedContent* c = counted(S);
  ++c->solves;
  return SUNLinSolSolve(c->inner, A, x, b, tol);
}
sunindextype counted_lastflag(SUNLinearSolver S) { return SUNLinSolLastFlag(counted(S)->inner); }
int counted_space(SUNLinearSolver S, long* lrw, long* liw) { return SUNLinSolSpace(counted(S)->inner, lrw, liw); }
int counted_free(SUNLinearSolver S) {
  S->content = nullptr;  // owned by the adapter, like the inner solver
  SUNLinSolFreeEmpty(S);
  return SUNLS_SUCCESS;
}

SUNLinearSolver make_counted(SUNLinearSolver inner, CountedContent* content, SUNContext ctx) {
  SUNLinearSolver S = SUNLinSolNewEmpty(ctx);
  if (!S) return nullptr;
  content->inner = inner;
  S->content = content;
  S->ops->gettype = counted_gettype;
  S->ops->getid = counted_getid;
  S->ops->initialize = counted_initialize;
  S->ops->setup = counted_setup;
  S->ops->solve = counted_solve;
  S->ops->lastflag = counted_lastflag;
  S->ops->space = counted_space;
  S->ops->free = counted_free;
  return S;
}

// KINSOL's memory, owned like the other SUNDIALS objects.
void free_kinsol(void* mem) { KINFree(&mem); }
using KinsolMemory = sundials::Handle<void*, free_kinsol>;

// ---------------------------------------------------------------------------------------------
class KinsolSolver final : public AlgebraicSolver {
 public:
  explicit KinsolSolver(KinsolConfig c) : c_(std::move(c)), ctx_(sundials::make_context()) {}
  // release() first: the counting decorator's content (lsc_) is declared after the handles.
  ~KinsolSolver() override { release(); }
  KinsolSolver(const KinsolSolver&) = delete;
  KinsolSolver& operator=(const KinsolSolver&) = delete;

  std::string name() const override { return c_.name; }

  SolveReport solve(AlgebraicSystem& system, double* x) override {
    const auto t0 = Clock::now();
    SolveReport rep;
    rep.residual_norm = std::numeric_limits<double>::quiet_NaN();
    if (!ctx_) {
      rep.conclude(Termination::LibraryError, "SUNContext_Create failed");
      return rep;
    }
    auto bound = P_.bind(system);
    if (bound == ScaledSystem::Bind::Invalid) {
      rep.conclude(Termination::InvalidInput, "invalid system: " + P_.error());
      return rep;
    }
    if (bound == ScaledSystem::Bind::Rebuilt || !kmem_) {
      std::string why;
      if (!rebuild(why)) {
        release();
        rep.conclude(Termination::LibraryError, "KINSOL set-up failed: " + why);
        return rep;
      }
    }
    const int n = P_.n();
    P_.reset_counters();
    lsc_.setups = lsc_.solves = 0;
    lsc_.klu.fresh = lsc_.klu.refactors = lsc_.klu.retried = 0;
    fp_solves_ = 0;
    double* z = N_VGetArrayPointer(u_);
    const int outside = P_.to_z(x, z);  // the guess put inside the bounds, as for every back end
    j0_pending_ = false;

    std::string why, moved;
    Termination term = Termination::NoConvergence;
    long nni = 0;
    if (c_.constraints) {
      // Every solve: the bounds are not part of what bind() compares.
      std::string e = set_constraints(system);
      if (!e.empty()) {
        scaled::finish_report(P_, z, x, c_.tolerance, t0, rep);
        rep.conclude(Termination::LibraryError, "KINSetConstraints failed: " + e);
        return rep;
      }
      // KINSOL refuses a guess outside the constraints (KIN_ILL_INPUT): such a component is put
      // on its bound, as the least-squares adapters clamp theirs.
      const int k = outside + move_into_constraints(system, z);
      if (k) moved = " (initial guess moved into the constraints for " + std::to_string(k) + (k == 1 ? " unknown)" : " unknowns)");
    }
    // The start point is checked here, not by KINSOL: KINSOL accepts it only below 0.01 fnormtol
    // and would otherwise evaluate a Jacobian for a point that already meets the tolerance.
    // KINSOL's own evaluation of it is then served from the cache.
    if (!P_.residual(z, r_.data())) {
      term = Termination::InvalidValue, why = "residual not finite at the initial guess";
    } else if (max_norm(r_.data(), n) <= c_.tolerance) {
      why = "initial guess within tolerance: |r|max " + sci(max_norm(r_.data(), n));
    } else if (c_.strategy == Strategy::FixedPoint && !factorize_j0(z, why, term)) {
      why += " at the initial guess";
    } else {
      const int strategy = c_.strategy == Strategy::LineSearch   ? KIN_LINESEARCH
                           : c_.strategy == Strategy::FullNewton ? KIN_NONE
                           : c_.strategy == Strategy::Picard     ? KIN_PICARD
                                                                 : KIN_FP;
      lsc_.factor_this_solve = lsc_.failed_this_solve = false;
      N_Vector fscale = ones_;
      if (c_.fscale_jacobian && (c_.strategy == Strategy::LineSearch || c_.strategy == Strategy::FullNewton)) {
        fscale = equilibrate(z);
        // KINSOL stops on max_i |f_scale_i F_i| <= fnormtol: with fnormtol = tolerance * min_i
        // f_scale_i that implies |F|max <= tolerance, our test (which still decides, below).
        KINSetFuncNormTol(kmem_, c_.tolerance * N_VMin(fscale));
      }
      best_norm_ = max_norm(r_.data(), n);
      std::memcpy(zbest_.data(), z, sizeof(double) * n);
      int flag = KIN_SUCCESS, restarts = 0;
      long calls = 0;  // KINSOL iterations including those that only evaluated G
      for (;;) {
        last_error_.clear();
        fp_stop_ = FpStop::None;
        saw_nonfinite_ = false;
        KINSetNumMaxIters(kmem_, c_.max_iterations - calls);
        flag = KINSol(kmem_, u_, strategy, ones_, fscale);
        long run = 0;
        KINGetNumNonlinSolvIters(kmem_, &run);
        calls += run;
        // KIN_FP counts the call to G in which the adapter stopped it, which made no step.
        nni += fp_stop_ == FpStop::None ? run : run - 1;
        if (fp_stop_ != FpStop::Restart || calls >= c_.max_iterations) break;
        // Anderson's least-squares problem has gone degenerate: start again from the best
        // iterate with an empty history (J0 is kept: it is the Jacobian of this solve's start).
        std::memcpy(z, zbest_.data(), sizeof(double) * n);
        ++restarts;
      }
      if (fp_stop_ == FpStop::Converged) std::memcpy(z, zstop_.data(), sizeof(double) * n);
      if (fp_stop_ == FpStop::Restart) std::memcpy(z, zbest_.data(), sizeof(double) * n);
      const double norm = P_.norm_at(z);
      std::string its = " after " + std::to_string(nni) + " iterations";
      if (restarts)
        its += " (" + std::to_string(restarts) + " Anderson restarts from the best iterate after |r|max grew " +
               sci(kRestartGrowth) + "x)";
      if (fp_stop_ == FpStop::Converged) {
        why = "|r|max " + sci(norm) + " <= tolerance " + sci(c_.tolerance) + its +
              " (residual tested by the adapter inside G; KIN_FP tests only the step)";
      } else if (fp_stop_ == FpStop::Restart) {
        term = Termination::MaxIterations, why = "max_iterations (" + std::to_string(c_.max_iterations) + ") used up; best |r|max " + sci(norm) + its;
      } else if (fp_stop_ == FpStop::SolveFailed) {
        term = Termination::SingularJacobian, why = "linear solve with J0 failed at fixed-point iterate " + std::to_string(nni);
      } else {
        term = kin_termination(flag), why = flag_name(flag);
        if (flag < 0 && !last_error_.empty()) why += " (" + last_error_ + ")";
        if (flag < 0 && saw_nonfinite_) why += " (the residual was not finite at a point KINSOL tried)";
        // KIN_PICARD reports a failed setup as KIN_SYSFUNC_FAIL.
        if (flag < 0 && lsc_.failed_this_solve) why += " (" + setup_failure_words(lsc_.last_setup_flag) + ")";
        why += norm <= c_.tolerance ? ": |r|max " + sci(norm) + " <= tolerance " + sci(c_.tolerance) + its
                                    : ": |r|max " + sci(norm) + " > tolerance " + sci(c_.tolerance) + its;
      }
    }
    why += moved;
    if (c_.klu && (lsc_.klu.fresh > 0 || lsc_.klu.refactors > 0)) {
      why += " [KLU: " + std::to_string(lsc_.klu.fresh) + " fresh, " + std::to_string(lsc_.klu.refactors) + " refactor";
      if (lsc_.klu.retried) why += ", " + std::to_string(lsc_.klu.retried) + " refactor failed, redone fresh";
      why += "]";
    }
    scaled::finish_report(P_, z, x, c_.tolerance, t0, rep);
    rep.iterations = static_cast<int>(nni);
    rep.linear_solves = static_cast<int>(c_.strategy == Strategy::FixedPoint ? fp_solves_ : lsc_.solves);
    rep.conclude(term, why);
    return rep;
  }

 private:
  enum class FpStop { None, Converged, Restart, SolveFailed };
  // Residual growth over the best iterate at which the Anderson history is thrown away.
  static constexpr double kRestartGrowth = 100.0;

  static int sys_fn(N_Vector u, N_Vector f, void* self) {
    return static_cast<KinsolSolver*>(self)->eval(N_VGetArrayPointer(u), N_VGetArrayPointer(f));
  }
  static int jac_fn(N_Vector u, N_Vector, SUNMatrix J, void* self, N_Vector, N_Vector) {
    auto* s = static_cast<KinsolSolver*>(self);
    if (s->lsc_.freeze && s->lsc_.factor_this_solve) return 0;  // L stays J(z0): see counted_setup
    const double* zu = N_VGetArrayPointer(u);
    if (s->j0_pending_ && std::memcmp(zu, s->zj0_.data(), sizeof(double) * s->P_.n()) == 0) {
      // J(z0), evaluated for f_scale = jacobian, is still in jv_: not evaluated twice.
      s->j0_pending_ = false;
      if (!s->j0_finite_) return 1;
    } else if (!s->P_.jacobian(zu, s->jv_.data())) {
      return 1;  // KINSOL reports KIN_LSETUP_FAIL
    }
    s->load(J);
    return 0;
  }
  // Keeps KINSOL's words for the report instead of printing them to stderr on every failure.
  static void on_error(int /*code*/, const char* module, const char* function, char* msg, void* self) {
    auto* s = static_cast<KinsolSolver*>(self);
    s->last_error_ = std::string(module ? module : "") + "::" + (function ? function : "") + ": " + (msg ? msg : "");
  }

  int eval(const double* z, double* out) {
    if (c_.strategy != Strategy::FixedPoint) {
      if (P_.residual_cached(z, out)) return 0;
      saw_nonfinite_ = true;
      // KIN_LINESEARCH and KIN_NONE halve the step on a recoverable failure; KIN_PICARD ignores
      // positive values and would iterate on NaN, so there it must be unrecoverable.
      return c_.strategy == Strategy::LineSearch || c_.strategy == Strategy::FullNewton ? 1 : -1;
    }
    double* r = N_VGetArrayPointer(rvec_);
    const bool finite = P_.residual_cached(z, r);
    const double norm = finite ? max_norm(r, P_.n()) : std::numeric_limits<double>::infinity();
    if (norm <= c_.tolerance) {
      fp_stop_ = FpStop::Converged;
      std::memcpy(zstop_.data(), z, sizeof(double) * P_.n());
      return -1;
    }
    if (!(norm <= kRestartGrowth * best_norm_)) {
      fp_stop_ = FpStop::Restart;
      return -1;
    }
    if (norm < best_norm_) {
      best_norm_ = norm;
      std::memcpy(zbest_.data(), z, sizeof(double) * P_.n());
    }
    ++fp_solves_;
    if (SUNLinSolSolve(inner_, J_, dvec_, rvec_, 0.0) != SUNLS_SUCCESS) {
      fp_stop_ = FpStop::SolveFailed;
      return -1;
    }
    const double* d = N_VGetArrayPointer(dvec_);
    for (int i = 0; i < P_.n(); ++i) out[i] = z[i] - d[i];
    return 0;
  }

  // J into the SUNMatrix. KINSOL zeroes J (values and, for sparse, the index arrays) before
  // each Jacobian call, so the pattern is written every time.
  void load(SUNMatrix J) {
    const SparsityPattern& p = P_.pattern();
    const int n = P_.n();
    if (c_.klu) {
      sunindextype* ip = SUNSparseMatrix_IndexPointers(J);
      sunindextype* iv = SUNSparseMatrix_IndexValues(J);
      double* v = SUNSparseMatrix_Data(J);
      for (int i = 0; i <= n; ++i) ip[i] = p.row_ptr[i];
      for (int k = 0; k < p.nnz(); ++k) {
        iv[k] = p.col[k];
        v[k] = jv_[k];
      }
    } else {
      for (int i = 0; i < n; ++i)
        for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) SUNDenseMatrix_Column(J, p.col[k])[i] = jv_[k];
    }
  }

  std::string setup_failure_words(int flag) const {
    std::string w = "SUNLinSolSetup returned " + std::to_string(flag);
    if (flag == SUNLS_LUFACT_FAIL) return w + ": SUNLS_LUFACT_FAIL, zero pivot, singular Jacobian";
    if (c_.klu && inner_) {
      const int status = SUNLinSol_KLUGetCommon(inner_)->status;
      return w + (status == KLU_SINGULAR ? ": KLU_SINGULAR, singular Jacobian" : ": KLU status " + std::to_string(status));
    }
    return w;
  }

  // Hands the constraint codes of the system's bounds to KINSOL when they differ from the last
  // ones (KINSetConstraints copies the vector; NULL clears them). Returns KINSOL's error or "".
  std::string set_constraints(AlgebraicSystem& system) {
    const int n = P_.n();
    const std::vector<double>& lo = system.lower_bounds();
    const std::vector<double>& hi = system.upper_bounds();
    std::vector<double> codes(n);
    bool any = false;
    for (int j = 0; j < n; ++j) any = (codes[j] = constraint_code(lo, hi, j)) != 0.0 || any;
    if (constraints_known_ && codes == codes_) return {};
    double* c = N_VGetArrayPointer(cons_);
    std::copy(codes.begin(), codes.end(), c);
    last_error_.clear();
    if (KINSetConstraints(kmem_, any ? cons_.get() : nullptr) != KIN_SUCCESS) {
      constraints_known_ = false;
      return last_error_.empty() ? "rejected" : last_error_;
    }
    codes_ = std::move(codes);
    constraints_known_ = true;
    return {};
  }

  // Puts each component of z that violates its constraint on its bound (in z); returns how many.
  int move_into_constraints(AlgebraicSystem& system, double* z) const {
    const std::vector<double>& lo = system.lower_bounds();
    const std::vector<double>& hi = system.upper_bounds();
    const std::vector<double>& sc = P_.scales();
    int moved = 0;
    for (int j = 0; j < P_.n(); ++j) {
      const double code = codes_[j];
      const bool bad = (code == 1.0 && z[j] < 0.0) || (code == 2.0 && !(z[j] > 0.0)) ||
                       (code == -1.0 && z[j] > 0.0) || (code == -2.0 && !(z[j] < 0.0));
      if (!bad) continue;
      z[j] = code > 0.0 ? lo[j] / sc[j] : hi[j] / sc[j];
      ++moved;
    }
    return moved;
  }

  // f_scale_i = 1 / max_j |J_ij(z0)| (1 for a row that is all zero or not finite), the row
  // equilibration the KINSOL guide advises for a guess far from the root: it makes KINSOL's
  // merit function 0.5 |f_scale F|^2 weigh each equation by its sensitivity instead of by the
  // model's scaling. J(z0) stays in jv_ for KINSOL's first Jacobian call at z0.
  N_Vector equilibrate(const double* z) {
    const int n = P_.n();
    const SparsityPattern& p = P_.pattern();
    j0_finite_ = P_.jacobian(z, jv_.data());
    j0_pending_ = true;
    std::memcpy(zj0_.data(), z, sizeof(double) * n);
    double* f = N_VGetArrayPointer(fscale_);
    for (int i = 0; i < n; ++i) {
      double m = 0.0;
      for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) m = std::max(m, std::abs(jv_[k]));
      // Capped so that KINSOL's L2 norm of f_scale F cannot overflow on a row that is nearly
      // constant at the guess.
      f[i] = m > 0.0 && std::isfinite(m) ? std::clamp(1.0 / m, 1e-100, 1e100) : 1.0;
    }
    return fscale_;
  }

  bool factorize_j0(const double* z, std::string& why, Termination& term) {
    if (!P_.jacobian(z, jv_.data())) {
      term = Termination::InvalidValue, why = "Jacobian not finite";
      return false;
    }
    SUNMatZero(J_);
    load(J_);
    ++lsc_.setups;
    const int flag = c_.klu ? klu_setup(lsc_.klu, inner_, J_) : SUNLinSolSetup(inner_, J_);
    if (flag != SUNLS_SUCCESS) {
      term = Termination::SingularJacobian, why = "factorisation of J0 failed (" + setup_failure_words(flag) + ")";
      return false;
    }
    return true;
  }

  bool rebuild(std::string& why) {
    release();
    const int n = P_.n();
    const int nnz = std::max(P_.nnz(), 1);
    const bool fp = c_.strategy == Strategy::FixedPoint;
    // Serial vectors with their arithmetic compiled here (Debian's SUNDIALS 6.4 is built at -O0;
    // KINSOL's clones of u_ copy its operations).
    u_ = sundials::new_serial_vector(n, ctx_);
    ones_ = sundials::new_serial_vector(n, ctx_);
    fscale_ = sundials::new_serial_vector(n, ctx_);
    cons_ = sundials::new_serial_vector(n, ctx_);
    if (fp) {
      rvec_ = sundials::new_serial_vector(n, ctx_);
      dvec_ = sundials::new_serial_vector(n, ctx_);
    }
    if (!u_ || !ones_ || !fscale_ || !cons_ || (fp && (!rvec_ || !dvec_))) return (why = "N_VNew_Serial failed"), false;
    N_VConst(1.0, ones_);
    J_ = c_.klu ? SUNSparseMatrix(n, n, nnz, CSR_MAT, ctx_) : SUNDenseMatrix(n, n, ctx_);
    if (!J_) return (why = "matrix allocation failed"), false;
    inner_ = c_.klu ? SUNLinSol_KLU(u_, J_, ctx_) : SUNLinSol_Dense(u_, J_, ctx_);
    if (!inner_) return (why = c_.klu ? "SUNLinSol_KLU failed" : "SUNLinSol_Dense failed"), false;
    lsc_ = CountedContent{};
    lsc_.freeze = c_.strategy == Strategy::Picard;
    lsc_.dense = !c_.klu;
    if (fp) {
      if (SUNLinSolInitialize(inner_) != SUNLS_SUCCESS) return (why = "SUNLinSolInitialize failed"), false;
    } else {
      counted_ls_ = make_counted(inner_, &lsc_, ctx_);
      if (!counted_ls_) return (why = "SUNLinSolNewEmpty failed"), false;
    }
    kmem_ = KINCreate(ctx_);
    if (!kmem_) return (why = "KINCreate failed"), false;
    auto ok = [&](int flag, const char* what) {
      if (flag == KIN_SUCCESS) return true;
      why = std::string(what) + " returned " + std::to_string(flag) + (last_error_.empty() ? "" : ": " + last_error_);
      return false;
    };
    if (!ok(KINSetErrHandlerFn(kmem_, on_error, this), "KINSetErrHandlerFn")) return false;
    if (!ok(KINSetUserData(kmem_, this), "KINSetUserData")) return false;
    if (!ok(KINSetNumMaxIters(kmem_, c_.max_iterations), "KINSetNumMaxIters")) return false;
    if (fp) {
      // Anderson's least-squares problem is rank-deficient with more stored differences than
      // unknowns, and KINSOL does not guard against that.
      const long m = std::min<long>(c_.anderson_depth, n);
      if (!ok(KINSetMAA(kmem_, m), "KINSetMAA")) return false;
      if (!ok(KINSetDamping(kmem_, c_.damping), "KINSetDamping")) return false;
      if (!ok(KINSetDampingAA(kmem_, c_.damping), "KINSetDampingAA")) return false;
    }
    if (!ok(KINInit(kmem_, sys_fn, u_), "KINInit")) return false;
    if (!fp) {
      if (!ok(KINSetLinearSolver(kmem_, counted_ls_, J_), "KINSetLinearSolver")) return false;
      if (!ok(KINSetJacFn(kmem_, jac_fn), "KINSetJacFn")) return false;
      // Picard keeps L = J(z0) for the whole solve; see CountedContent::freeze for why this alone
      // is not enough.
      const long msbset = c_.strategy == Strategy::Picard ? c_.max_iterations + 1L : c_.max_setup_calls;
      if (!ok(KINSetMaxSetupCalls(kmem_, msbset), "KINSetMaxSetupCalls")) return false;
      if (!ok(KINSetFuncNormTol(kmem_, c_.tolerance), "KINSetFuncNormTol")) return false;
      // Gives up only on steps far below what the tolerance implies for an O(1) Jacobian.
      if (!ok(KINSetScaledStepTol(kmem_, 1e-3 * c_.tolerance), "KINSetScaledStepTol")) return false;
    } else {
      // KIN_FP's step test is only a stagnation guard here; the residual test is in G.
      if (!ok(KINSetFuncNormTol(kmem_, 1e-4 * c_.tolerance), "KINSetFuncNormTol")) return false;
    }
    r_.assign(n, 0.0);
    jv_.assign(P_.nnz(), 0.0);
    zstop_.assign(n, 0.0);
    zbest_.assign(n, 0.0);
    zj0_.assign(n, 0.0);
    j0_pending_ = constraints_known_ = false;
    codes_.assign(n, 0.0);
    return true;
  }

  // Frees what rebuild made, KINSOL's memory first (it refers to the rest); the context stays.
  void release() {
    kmem_.reset();
    counted_ls_.reset();
    inner_.reset();
    J_.reset();
    for (sundials::Vector* v : {&u_, &ones_, &fscale_, &cons_, &rvec_, &dvec_}) v->reset();
  }

  KinsolConfig c_;
  // Owners in creation order (sundials_handles.hpp): destroyed KINSOL memory first, context last.
  sundials::Context ctx_;
  sundials::Vector u_, ones_, fscale_, cons_, rvec_, dvec_;
  sundials::Matrix J_;
  sundials::LinearSolver inner_, counted_ls_;
  KinsolMemory kmem_;
  CountedContent lsc_;
  ScaledSystem P_;
  std::vector<double> r_, jv_, zstop_;
  std::string last_error_;
  FpStop fp_stop_ = FpStop::None;
  bool saw_nonfinite_ = false;
  double best_norm_ = 0.0;
  std::vector<double> zbest_;
  long fp_solves_ = 0;
  // f_scale = jacobian: J(z0) in jv_ awaiting KINSOL's first Jacobian call at zj0_.
  std::vector<double> zj0_;
  bool j0_pending_ = false, j0_finite_ = false;
  // constraints = bounds: the codes last handed to KINSetConstraints.
  std::vector<double> codes_;
  bool constraints_known_ = false;
};

// ---------------------------------------------------------------------------------------------
OptionDoc linear_solver_doc() {
  return choice_option("linear_solver", "klu", {"klu", "dense"},
                       "klu (SUNSparseMatrix CSR + SUNLinSol_KLU) or dense (SUNDenseMatrix + SUNLinSol_Dense)");
}

void read_common(const OptionValues& o, KinsolConfig& c) {
  c.tolerance = o.real("tolerance");
  c.max_iterations = o.integer("max_iterations");
  c.klu = o.text("linear_solver") == "klu";
}

BackendInfo info(const std::string& name, const std::string& summary, std::vector<OptionDoc> docs,
                 void (*read_specific)(const OptionValues&, KinsolConfig&), Strategy strategy) {
  BackendInfo b;
  b.name = name;
  b.kind = BackendKind::Algebraic;
  b.summary = summary;
  b.options = std::move(docs);
  b.make = [name, docs = b.options, read_specific, strategy](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
    const OptionValues o(name, docs, m);
    KinsolConfig c;
    c.name = name;
    c.strategy = strategy;
    read_common(o, c);
    if (read_specific) read_specific(o, c);
    return std::make_unique<KinsolSolver>(c);
  };
  return b;
}

}  // namespace

std::vector<BackendInfo> kinsol_backends() {
  std::vector<BackendInfo> v;
  v.push_back(info("kinsol",
                   "SUNDIALS KINSOL Newton, KIN_LINESEARCH (or KIN_NONE: full steps), user Jacobian, modified Newton "
                   "(Jacobian reuse)",
                   {scaled::tolerance_doc(), scaled::max_iterations_doc(), linear_solver_doc(),
                    integer_option("max_setup_calls", "10", at_least(1),
                     "KINSetMaxSetupCalls: iterations between Jacobian evaluations (10 is KINSOL's modified Newton; "
                     "1 is exact Newton)"),
                    choice_option("strategy", "linesearch", {"linesearch", "none"},
                     "linesearch: KIN_LINESEARCH as shipped (backtracking on 0.5|F|^2); none: KIN_NONE, full Newton "
                     "steps (a step to a non-finite residual is still halved by KINSOL)"),
                    choice_option("f_scale", "unit", {"unit", "jacobian"},
                     "KINSOL's f_scale. unit: 1, the residuals being already scaled per equation by the model; "
                     "jacobian: f_scale_i = 1 / max_j |dr_i/dz_j| at the initial guess of each solve (row "
                     "equilibration, as the KINSOL guide advises for a guess far from the root; one Jacobian at the "
                     "guess, which KINSOL's first iteration then uses). It changes the line search's merit function "
                     "and KINSOL's stopping test, not the Newton step; fnormtol becomes tolerance * min f_scale so "
                     "that KINSOL stops no earlier than |r|max <= tolerance, which the adapter checks in any case. "
                     "Default unit: on the re400 start-up jacobian does not get KIN_LINESEARCH through, and with "
                     "strategy=none its stricter fnormtol costs about 9 % more iterations"),
                    choice_option("constraints", "none", {"none", "bounds"},
                     "none, or bounds: KINSetConstraints from the system's bounds, u >= 0 where the lower bound is 0, "
                     "u > 0 where it is positive, u <= 0 / u < 0 for an upper bound of 0 / below 0 (KINSOL knows only "
                     "signs: other bounds, and the +-1e300 'no bound' markers, are not passed on). KINSOL cuts a step "
                     "that would cross to 0.9 of the way to zero, which keeps a square root or a log evaluable, but "
                     "can stall an unknown whose root is on its bound (a closed valve's opening). A guess outside is put "
                     "on its bound. Default none: on re400 (strategy=none, max_setup_calls=1) bounds takes the same "
                     "iterations, so nothing is gained for the check at every step")},
                   [](const OptionValues& o, KinsolConfig& c) {
                     c.max_setup_calls = o.integer("max_setup_calls");
                     c.strategy = o.text("strategy") == "none" ? Strategy::FullNewton : Strategy::LineSearch;
                     c.fscale_jacobian = o.text("f_scale") == "jacobian";
                     c.constraints = o.text("constraints") == "bounds";
                   },
                   Strategy::LineSearch));
  v.push_back(info("kinsol-picard",
                   "SUNDIALS KINSOL, KIN_PICARD with L = Jacobian at the initial guess (chord iteration)",
                   {scaled::tolerance_doc(), scaled::max_iterations_doc(), linear_solver_doc()}, nullptr, Strategy::Picard));
  v.push_back(info("kinsol-anderson",
                   "SUNDIALS KINSOL, KIN_FP with Anderson acceleration on G(z) = z - J0^{-1} r(z), J0 at the initial guess",
                   {scaled::tolerance_doc(), scaled::max_iterations_doc(), linear_solver_doc(),
                    integer_option("anderson_depth", "5", at_least(0),
                                   "KINSetMAA: stored iterate differences (capped at the system size; 0 = plain "
                                   "fixed point)"),
                    real_option("damping", "1.0", {0.0, 1.0, true, false},
                                "KINSetDamping and KINSetDampingAA: beta in (0, 1], 1 = undamped")},
                   [](const OptionValues& o, KinsolConfig& c) {
                     c.anderson_depth = o.integer("anderson_depth");
                     c.damping = o.real("damping");
                   },
                   Strategy::FixedPoint));
  return v;
}

}  // namespace lpesim::solvers
