// The `ida` back end: SUNDIALS IDA (6.x) on a DaeSystem.
//
// IDA steps in IDA_ONE_STEP mode toward the end of the current segment, and the output times
// each step passes are interpolated (IDAGetDky), so that neither the steps nor their cost depend
// on the output interval; max_steps bounds the steps between two outputs. Breakpoints are IDA
// stop times; roots and breakpoints end a segment, after which on_event, IDAReInit and
// IDACalcIC start the next.
#include "solvers/backends/ida.hpp"

#include <ida/ida.h>
#include <ida/ida_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <klu.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/klu_replay.hpp"
#include "solvers/backends/sundials_handles.hpp"

namespace lpesim::solvers {

std::vector<OptionDoc> ida_option_docs() {
  return {
      real_option("rtol", "1e-6", positive(), "relative tolerance of IDA's local error test"),
      // atol = 0 would make the error weight of a component that is exactly 0 infinite (IDA_BAD_EWT).
      real_option("atol", "1e-8", positive(), "absolute tolerance, multiplied per component by the model's scale of w"),
      choice_option("linear_solver", "klu", {"klu", "dense"}, "klu (sparse, CSR pattern of the model) | dense"),
      integer_option("max_order", "5", between(1, 5), "maximum BDF order, 1..5"),
      integer_option("max_steps", "100000", at_least(1), "maximum internal steps between two outputs (or an output and a restart)"),
      real_option("initial_step", "0", nonnegative(), "first step size; 0 = IDA chooses"),
      real_option("max_step", "0", nonnegative(), "largest step size; 0 = unlimited"),
      real_option("min_step", "0", nonnegative(),
                  "smallest step size; 0 = 4 ulp of max(1, |t0|, |t_end|), below which t cannot advance"),
      bool_option("corner_rates", "true",
                  "after IDACalcIC at each (re)initialisation, the algebraic components' rates from the system "
                  "(DaeSystem::algebraic_rates: after an input's corner or an event), not the rates before it"),
      bool_option("suppress_alg", "false", "exclude algebraic components from the local error test"),
      // IDA's nonlinear-solver knobs (IDA guide, "Optional inputs for IDA"); defaults are IDA's.
      real_option("delta_cj", "0.25", OptionRange{0.0, 1.0, false, true},
                  "IDASetDeltaCjLSetup: how far cj = alpha/h may drift from the Jacobian's before a new one"),
      integer_option("max_nonlin_iters", "4", at_least(1), "IDASetMaxNonlinIters: Newton iterations per step"),
      real_option("nonlin_conv_coef", "0.33", positive(), "IDASetNonlinConvCoef: Newton's safety factor on the error test"),
      bool_option("step_limits", "false",
                  "after every step, the component of w whose weighted local error estimate "
                  "(IDAGetEstLocalErrors times IDAGetErrWeights) is the largest: what limits the step size; "
                  "counted per component (a run's summary lists the most frequent) and logged step by step "
                  "(lpesim run writes ida_steps.csv)"),
      real_option("rate_floor", "0.01", nonnegative(),
                  "the algebraic unknowns that are the states' rates (y' = x[rate]) are tested relative to "
                  "max(|x|, rate_floor * scale), not to |x| alone; 0: like every other component"),
      integer_option("max_events", "10000", at_least(0),
                     "give up after this many root events (guards against chattering modes)"),
      choice_option("reinit_guess", "nested", {"nested", "previous"},
                    "read by the engine harness, not by IDA: the guess of the algebraic unknowns handed to IDACalcIC "
                    "after an event, 'nested' (the nested plan solved in the new mode) or 'previous' (the values "
                    "before the event)"),
  };
}

namespace {

struct Settings {
  double rtol, atol;
  bool dense;
  int max_order;
  long max_steps;
  double initial_step, max_step, min_step;
  bool suppress_alg;
  double delta_cj;
  int max_nonlin_iters;
  double nonlin_conv_coef;
  bool step_limits;
  bool corner_rates;
  double rate_floor;
  int max_events;
};

Settings read_settings(const OptionMap& m) {
  static const std::vector<OptionDoc> docs = ida_option_docs();
  const OptionValues o("ida", docs, m);
  Settings s{};
  s.rtol = o.real("rtol");
  s.atol = o.real("atol");
  s.dense = o.text("linear_solver") == "dense";
  s.max_order = o.integer("max_order");
  s.max_steps = o.integer("max_steps");
  s.initial_step = o.real("initial_step");
  s.max_step = o.real("max_step");
  s.min_step = o.real("min_step");
  s.suppress_alg = o.flag("suppress_alg");
  s.delta_cj = o.real("delta_cj");
  s.max_nonlin_iters = o.integer("max_nonlin_iters");
  s.nonlin_conv_coef = o.real("nonlin_conv_coef");
  s.step_limits = o.flag("step_limits");
  s.corner_rates = o.flag("corner_rates");
  s.rate_floor = o.real("rate_floor");
  s.max_events = o.integer("max_events");
  return s;
}

}  // namespace

BackendInfo ida_backend_info() {
  return {"ida", BackendKind::Dae,
          "SUNDIALS IDA: variable-order BDF on the whole DAE w = [y; x], KLU or dense, with events",
          ida_option_docs(), {}, [](const OptionMap& o) { (void)read_settings(o); }};
}

namespace {

// A SUNLinearSolver on KLU (SUNDIALS' generic linear solver interface: a table of operations
// and a content) that does the symbolic analysis (BTF, then the AMD fill-reducing ordering)
// once per sparsity pattern, not once per Jacobian or per re-initialisation.
//
// Why not SUNLinSol_KLU: it analyses the pattern again at every SUNLinSolInitialize, that is at
// every IDAReInit and IDACalcIC, and it can only be made to choose new pivots by
// SUNLinSol_KLUReInit, which throws the analysis away too; this adapter used to call that at
// every Jacobian, and the analyses were a quarter of a start-up's instructions. Its refactor
// path also fails for good on the first exactly zero pivot (klu_refactor halts on it, and the
// step-size retries refactor with the same pivot order), which an old pivot order can meet
// across the model's mode changes and kinks (this adapter's earlier comment records one at the
// starter's burn-out).
//
// Here the numeric factorisation is klu_refactor on the previous pivot order (no partial
// pivoting search, no allocation) while it stays sound, also across (re-)initialisations, and
// klu_factor (pivots chosen anew on the same analysis) when it is not: at the first Jacobian;
// when klu_refactor meets a zero pivot; and when KLU's cheap estimate of the reciprocal condition
// number (smallest over largest |U_kk|) falls below kMinRcond, SUNDIALS' own test
// (unit roundoff^(2/3), sunlinsol_klu.c), which there only triggers a condition-number
// estimate first.
//
// The matrix is CSR (the model's pattern); KLU reads it as the CSC matrix of A^T, factors that,
// and klu_tsolve solves A x = b with it (what SUNLinSol_KLU does for CSR).
//
// Between two klu_factor calls, the refactorisations and the solves are KluReplay's: KLU's
// operations, read off the factorisation once and replayed without KLU's interpretation, with
// its divisions done as multiplications by reciprocals (klu_replay.hpp). Where the replay
// cannot be built the calls are KLU's.
static_assert(std::is_same_v<sunindextype, SuiteSparse_long>, "SUNDIALS and KLU index types differ");

struct Klu {
  klu_l_common common{};
  klu_l_symbolic* symbolic = nullptr;
  klu_l_numeric* numeric = nullptr;
  KluReplay replay;                        // built after each klu_factor of a CSR matrix
  bool fresh_pivots = true;                // the next setup factors with pivoting (klu_factor)
  std::vector<sunindextype> ptr, idx;      // the pattern the analysis is of
  IdaWork* counts = nullptr;
  int last_flag = 0;

  static constexpr double kMinRcond = 3.666852862501036e-11;  // (2^-52)^(2/3)

  ~Klu() {
    if (numeric) klu_l_free_numeric(&numeric, &common);
    if (symbolic) klu_l_free_symbolic(&symbolic, &common);
  }
};

Klu& klu_of(SUNLinearSolver S) { return *static_cast<Klu*>(S->content); }

SUNLinearSolver_Type klu_type(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID klu_id(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }

// IDA calls this at IDAInit/IDAReInit (through IDACalcIC or the first IDASolve). The analysis
// and the pivot order are kept: the pattern is the union over the modes, and the new mode's
// first Jacobian is refactored on the old order, or factored with new pivots where that order
// is unsound (a zero pivot, or the condition test below). On the reference start-up at rtol
// 1e-4 that takes 12 factorisations with pivoting for its 29 restarts instead of 62, for the same
// steps (within 1 %) and accuracy; the pivot searches and the replay's readings of new orders were
// about 4 % of its wall time.
int klu_initialize(SUNLinearSolver S) { return klu_of(S).last_flag = SUNLS_SUCCESS; }

int klu_setup(SUNLinearSolver S, SUNMatrix A) {
  Klu& k = klu_of(S);
  if (SUNMatGetID(A) != SUNMATRIX_SPARSE) return k.last_flag = SUNLS_ILL_INPUT;
  const sunindextype n = SUNSparseMatrix_NP(A);
  sunindextype* ptr = SUNSparseMatrix_IndexPointers(A);
  sunindextype* idx = SUNSparseMatrix_IndexValues(A);
  double* val = SUNSparseMatrix_Data(A);
  const sunindextype nnz = ptr[n];
  const bool same_pattern = k.symbolic && static_cast<sunindextype>(k.ptr.size()) == n + 1 &&
                            std::equal(ptr, ptr + n + 1, k.ptr.begin()) &&
                            static_cast<sunindextype>(k.idx.size()) == nnz && std::equal(idx, idx + nnz, k.idx.begin());
  if (!same_pattern) {
    k.replay.clear();
    if (k.numeric) klu_l_free_numeric(&k.numeric, &k.common);
    if (k.symbolic) klu_l_free_symbolic(&k.symbolic, &k.common);
    k.symbolic = klu_l_analyze(n, ptr, idx, &k.common);
    ++k.counts->symbolic_analyses;
    // Out of memory or an invalid pattern: no step size helps.
    if (!k.symbolic) return k.last_flag = SUNLS_PACKAGE_FAIL_UNREC;
    k.ptr.assign(ptr, ptr + n + 1);
    k.idx.assign(idx, idx + nnz);
    k.fresh_pivots = true;
  }
  if (!k.fresh_pivots && k.numeric) {
    ++k.counts->refactorizations;
    const bool sound = k.replay.built()
                           ? k.replay.refactor(val) && k.replay.rcond() >= Klu::kMinRcond
                           : klu_l_refactor(ptr, idx, val, k.symbolic, k.numeric, &k.common) &&
                                 klu_l_rcond(k.symbolic, k.numeric, &k.common) && k.common.rcond >= Klu::kMinRcond;
    if (sound) return k.last_flag = SUNLS_SUCCESS;
    ++k.counts->pivot_refreshes;
  }
  k.replay.invalidate();  // its programs stay, for the next pivot order that was met before
  if (k.numeric) klu_l_free_numeric(&k.numeric, &k.common);
  k.numeric = klu_l_factor(ptr, idx, val, k.symbolic, &k.common);
  ++k.counts->factorizations;
  // Singular (or out of memory): recoverable, IDA retries with a smaller step, whose matrix
  // (with a larger cj on the state rows) is another one.
  if (!k.numeric) return k.last_flag = SUNLS_PACKAGE_FAIL_REC;
  k.fresh_pivots = false;
  std::string why;  // a replay that cannot be built leaves the work to KLU, which is only slower
  if (SUNSparseMatrix_SparseType(A) == CSR_MAT) (void)k.replay.build(k.symbolic, k.numeric, &k.common, n, ptr, idx, why);
  return k.last_flag = SUNLS_SUCCESS;
}

int klu_solve(SUNLinearSolver S, SUNMatrix A, N_Vector x, N_Vector b, realtype) {
  Klu& k = klu_of(S);
  if (!k.numeric) return k.last_flag = SUNLS_MEM_NULL;
  const sunindextype n = SUNSparseMatrix_NP(A);
  double* xd = N_VGetArrayPointer(x);
  const double* bd = N_VGetArrayPointer(b);
  if (k.replay.built()) {
    k.replay.tsolve(bd, xd);
    return k.last_flag = SUNLS_SUCCESS;
  }
  if (xd != bd) std::memcpy(xd, bd, static_cast<size_t>(n) * sizeof(double));
  const bool ok = SUNSparseMatrix_SparseType(A) == CSR_MAT ? klu_l_tsolve(k.symbolic, k.numeric, n, 1, xd, &k.common)
                                                           : klu_l_solve(k.symbolic, k.numeric, n, 1, xd, &k.common);
  return k.last_flag = ok ? SUNLS_SUCCESS : SUNLS_PACKAGE_FAIL_REC;
}

sunindextype klu_last_flag(SUNLinearSolver S) { return klu_of(S).last_flag; }

int klu_free(SUNLinearSolver S) {
  if (!S) return SUNLS_SUCCESS;
  delete static_cast<Klu*>(S->content);
  S->content = nullptr;
  SUNLinSolFreeEmpty(S);
  return SUNLS_SUCCESS;
}

// A new KLU linear solver counting into counts (which must outlive it), or nullptr.
SUNLinearSolver new_klu_solver(SUNContext ctx, IdaWork* counts) {
  SUNLinearSolver S = SUNLinSolNewEmpty(ctx);
  if (!S) return nullptr;
  Klu* k = new Klu;
  k->counts = counts;
  if (!klu_l_defaults(&k->common)) {
    delete k;
    SUNLinSolFreeEmpty(S);
    return nullptr;
  }
  // AMD (KLU's own default; SUNLinSol_KLU chooses COLAMD): on the engine's DAE (n 203, 543
  // nonzeros, 61 diagonal blocks) L + U has 1043 nonzeros against COLAMD's 1236, and the
  // start-up at rtol 1e-4 takes 4 % fewer instructions for the same steps.
  k->common.ordering = 0;
  S->content = k;
  S->ops->gettype = klu_type;
  S->ops->getid = klu_id;
  S->ops->initialize = klu_initialize;
  S->ops->setup = klu_setup;
  S->ops->solve = klu_solve;
  S->ops->lastflag = klu_last_flag;
  S->ops->free = klu_free;
  return S;
}

}  // namespace

namespace {

// IDA's memory, owned like the other SUNDIALS objects (sundials_handles.hpp); the Run declares
// its owners in creation order, so that destruction frees IDA memory first, the context last.
void free_ida(void* mem) { IDAFree(&mem); }
using IdaMemory = sundials::Handle<void*, free_ida>;

// What the C callbacks reach through user_data. A C++ exception must not unwind through IDA's C
// frames, so callbacks catch, remember the message and return an unrecoverable error.
struct Callbacks {
  DaeSystem* dae = nullptr;
  const SparsityPattern* pattern = nullptr;
  bool dense = false;
  std::vector<double> jac_values;
  std::string exception;
  std::string last_message;  // IDA's last error or warning text, silenced from stderr
  // The latest time the system is asked about in this segment: the double just before its stop
  // time when the stop is a breakpoint (an input's corner or step), else unbounded. IDA steps
  // to a stop time with h = (tstop - tn)(1 - 4 u), and tn + h can round to tstop itself; the
  // residual there must still see the segment's inputs, their left limit at a step. Seeing the
  // next segment's instead, IDA's attempts to land on the stop failed one after the other and
  // drove h to hmin (re400_regulator.toml at its 3 s setpoint step, after a last-bit change of
  // the linear solves). The next segment, restarted at the breakpoint, sees its right limit.
  double t_last = std::numeric_limits<double>::infinity();
  double at(double t) const { return t < t_last ? t : t_last; }
};

void remember_exception(Callbacks& c, const char* where) {
  try {
    throw;
  } catch (const std::exception& e) {
    c.exception = std::string(where) + " threw: " + e.what();
  } catch (...) {
    c.exception = std::string(where) + " threw a non-standard exception";
  }
}

// No NaN or infinity in v[0..n): v * 0 is 0 for every finite v and NaN otherwise, so the sum
// of those products is 0 exactly when all are finite. Two at a time (GCC's vector extension)
// without an exit per element: the loop of isfinite tests with a return each cost 1.5 k
// instructions a residual of the engine's 203 unknowns, a sixth of the residual itself.
bool all_finite(const double* v, long n) {
  using Pair = double __attribute__((vector_size(16)));
  const Pair zero{0.0, 0.0};
  Pair acc = zero;
  long i = 0;
  for (; i + 2 <= n; i += 2) {
    Pair p;
    std::memcpy(&p, v + i, sizeof p);
    acc += p * zero;
  }
  double tail = acc[0] + acc[1];
  for (; i < n; ++i) tail += v[i] * 0.0;
  return tail == 0.0;
}

int residual_fn(realtype t, N_Vector yy, N_Vector yp, N_Vector rr, void* user_data) {
  auto& c = *static_cast<Callbacks*>(user_data);
  double* F = N_VGetArrayPointer(rr);
  try {
    c.dae->residual(c.at(t), N_VGetArrayPointer(yy), N_VGetArrayPointer(yp), F);
  } catch (...) {
    remember_exception(c, "DaeSystem::residual");
    return -1;
  }
  // Recoverable: IDA retries with a smaller step, which is what a model leaving its domain needs.
  return all_finite(F, N_VGetLength(rr)) ? 0 : 1;
}

int jacobian_fn(realtype t, realtype cj, N_Vector yy, N_Vector, N_Vector, SUNMatrix J, void* user_data, N_Vector,
                N_Vector, N_Vector) {
  auto& c = *static_cast<Callbacks*>(user_data);
  const SparsityPattern& p = *c.pattern;
  // Sparse: the values go straight into J, whose structure (the pattern, written once at setup)
  // IDA's SUNMatZero leaves alone (keep_structure); dense: through jac_values.
  double* values = c.dense ? c.jac_values.data() : SUNSparseMatrix_Data(J);
  try {
    c.dae->jacobian(c.at(t), N_VGetArrayPointer(yy), cj, values);
  } catch (...) {
    remember_exception(c, "DaeSystem::jacobian");
    return -1;
  }
  if (!all_finite(values, p.nnz())) return 1;
  if (c.dense) {
    SUNMatZero(J);
    for (int i = 0; i < p.rows; ++i)
      for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) SM_ELEMENT_D(J, i, p.col[k]) += c.jac_values[k];
  }
  return 0;
}

// SUNMatZero of the sparse Jacobian: IDA calls it before every Jacobian evaluation, and the
// library's (or even a memset of values, indices and pointers) then forces the pattern to be
// written again each time. jacobian_fn writes every value of the fixed pattern, so there is
// nothing to zero.
int keep_structure(SUNMatrix) { return 0; }

int root_fn(realtype t, N_Vector yy, N_Vector, realtype* g, void* user_data) {
  auto& c = *static_cast<Callbacks*>(user_data);
  try {
    c.dae->events(c.at(t), N_VGetArrayPointer(yy), g);
  } catch (...) {
    remember_exception(c, "DaeSystem::events");
    return -1;
  }
  return 0;
}

void error_handler(int, const char* module, const char* function, char* msg, void* user_data) {
  auto& c = *static_cast<Callbacks*>(user_data);
  c.last_message = std::string(module ? module : "") + "/" + (function ? function : "") + ": " + (msg ? msg : "");
}

std::string flag_name(long flag) {
  // IDAGetReturnFlagName returns a malloc'ed string.
  char* s = IDAGetReturnFlagName(flag);
  std::string r = s ? s : "IDA flag " + std::to_string(flag);
  std::free(s);
  return r;
}

std::string time_text(double t) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", t);
  return buf;
}

std::string check_structure(DaeSystem& dae, const std::vector<double>& w) {
  const int n = dae.size(), ns = dae.n_states();
  if (n <= 0 || ns < 0 || ns > n) return "bad DAE dimensions (n_states " + std::to_string(ns) + ", size " + std::to_string(n) + ")";
  if (static_cast<int>(w.size()) != n)
    return "w has " + std::to_string(w.size()) + " entries, the DAE " + std::to_string(n);
  if (static_cast<int>(dae.scales().size()) != n) return "scales() has the wrong size";
  if (dae.n_events() < 0) return "negative n_events()";
  const SparsityPattern& p = dae.jacobian_pattern();
  if (p.rows != n || p.cols != n || static_cast<int>(p.row_ptr.size()) != n + 1 || p.row_ptr[0] != 0 ||
      p.row_ptr[n] != p.nnz())
    return "jacobian_pattern() does not describe an n x n CSR matrix";
  for (int i = 0; i < n; ++i)
    if (p.row_ptr[i + 1] < p.row_ptr[i]) return "jacobian_pattern(): row_ptr decreases";
  for (int c : p.col)
    if (c < 0 || c >= n) return "jacobian_pattern(): column index out of range";
  return {};
}

class Run {
 public:
  Run(DaeSystem& dae, const Settings& s, double t0, double t_end, double dt, std::vector<double>& w, SolveReport& rep,
      IdaWork& work)
      : dae_(dae), s_(s), t0_(t0), t_end_(t_end), dt_(dt), w_(w), rep_(rep), work_(work) {}

  void execute() {
    rep_.t_reached = t0_;
    if (!prepare()) return;
    try {
      if (setup()) integrate();
    } catch (...) {
      std::string e;
      try {
        throw;
      } catch (const std::exception& ex) {
        e = ex.what();
      } catch (...) {
        e = "non-standard exception";
      }
      fail("DaeSystem threw at t = " + time_text(rep_.t_reached) + ": " + e);
    }
    harvest();
  }

 private:
  bool prepare() {
    if (!(t_end_ > t0_) || !std::isfinite(t0_) || !std::isfinite(t_end_))
      return fail("t_end (" + time_text(t_end_) + ") must be finite and after t0 (" + time_text(t0_) + ")",
                  Termination::InvalidInput);
    if (std::string e = check_structure(dae_, w_); !e.empty()) return fail(e, Termination::InvalidInput);
    teps_ = 1e-12 * std::max({1.0, std::abs(t0_), std::abs(t_end_)});
    if (dt_ > 0 && std::isfinite(dt_)) {
      const double r = (t_end_ - t0_) / dt_;
      if (r > 1e9) return fail("output_interval gives more than 1e9 output times", Termination::InvalidInput);
      n_out_ = std::max<long long>(1, static_cast<long long>(std::ceil(r - 1e-9)));
    }
    for (double b : dae_.breakpoints())
      if (b > t0_ + teps_ && b < t_end_ - teps_) breakpoints_.push_back(b);
    std::sort(breakpoints_.begin(), breakpoints_.end());
    return true;
  }

  bool fail(const std::string& why, Termination t = Termination::LibraryError) {
    rep_.converged = false;
    rep_.conclude(t, why);
    return false;
  }

  // What an IDA error flag means as a termination type.
  static Termination ida_termination(int flag) {
    switch (flag) {
      case IDA_TOO_MUCH_WORK: return Termination::MaxIterations;
      case IDA_ERR_FAIL:
      case IDA_CONV_FAIL:
      case IDA_TOO_MUCH_ACC: return Termination::Stagnation;      // the step size collapsed
      case IDA_LSETUP_FAIL:
      case IDA_LSOLVE_FAIL: return Termination::SingularJacobian;
      case IDA_RES_FAIL:
      case IDA_REP_RES_ERR:
      case IDA_FIRST_RES_FAIL: return Termination::InvalidValue;
      case IDA_ILL_INPUT: return Termination::InvalidInput;
      default: return Termination::LibraryError;
    }
  }

  // Turns an IDA error into the report; the state IDA returned (the solution at its last step)
  // is kept in w.
  bool fail_ida(const char* call, int flag, double t) {
    rep_.t_reached = t;
    copy_out();
    std::string r = std::string(call) + " failed with " + flag_name(flag) + " at t = " + time_text(t);
    if (!cb_.exception.empty()) r += ": " + cb_.exception;
    else if (!cb_.last_message.empty()) r += ": " + cb_.last_message;
    return fail(r, ida_termination(flag));
  }

  bool check(const char* call, int flag) { return flag >= 0 || fail_ida(call, flag, rep_.t_reached); }

  void copy_out() {
    if (yy_) std::copy(N_VGetArrayPointer(yy_), N_VGetArrayPointer(yy_) + n_, w_.begin());
  }

  double output_time(long long k) const { return k >= n_out_ ? t_end_ : t0_ + static_cast<double>(k) * dt_; }

  double next_stop(double t) const {
    for (double b : breakpoints_)
      if (b > t + teps_) return b;
    return t_end_;
  }

  bool setup() {
    n_ = dae_.size();
    const int ns = dae_.n_states();
    cb_.dae = &dae_;
    cb_.pattern = &dae_.jacobian_pattern();
    cb_.dense = s_.dense;
    cb_.jac_values.assign(cb_.pattern->nnz(), 0.0);

    ctx_ = sundials::make_context();
    if (!ctx_) return fail("SUNContext_Create failed");
    // IDA clones its work vectors from yy_, so they all use the compiled operations.
    yy_ = sundials::new_serial_vector(n_, ctx_);
    out_ = sundials::new_serial_vector(n_, ctx_);
    yp_ = sundials::new_serial_vector(n_, ctx_);
    id_ = sundials::new_serial_vector(n_, ctx_);
    atol_ = sundials::new_serial_vector(n_, ctx_);
    if (!yy_ || !out_ || !yp_ || !id_ || !atol_) return fail("N_VNew_Serial failed");
    if (s_.step_limits) {
      ele_ = sundials::new_serial_vector(n_, ctx_);
      ewt_ = sundials::new_serial_vector(n_, ctx_);
      if (!ele_ || !ewt_) return fail("N_VNew_Serial failed");
      work_.steps_logged = true;
    }
    const std::vector<double>& scales = dae_.scales();
    for (int i = 0; i < n_; ++i) {
      N_VGetArrayPointer(yy_)[i] = w_[i];
      N_VGetArrayPointer(yp_)[i] = 0.0;
      N_VGetArrayPointer(id_)[i] = i < ns ? 1.0 : 0.0;
      // A missing (zero or non-finite) scale must not give a zero or infinite error weight.
      const double sc = std::abs(scales[i]);
      N_VGetArrayPointer(atol_)[i] = s_.atol * (sc > 0 && std::isfinite(sc) ? sc : 1.0);
    }
    // The algebraic unknowns that are the states' rates (the DAE's y' = x[rate], so the
    // algebraic columns of the state rows): near equilibrium a rate is a small difference of
    // large terms (the stabilizer diaphragm's acceleration on the start-up: about 0.05 m/s^2
    // from forces of 600 N, its scale 250 m/s^2), and a test relative to its value alone holds
    // its error estimate to below what Newton's tolerance leaves in those terms: on the RE-400
    // start-up at rtol 1e-4 the error test then failed at every step from 1.3 to 2.0 s, at
    // order 1 (about 600 of 4200 steps). A floor of rate_floor times its scale under |x| in the
    // test (IDA never tests y' of a state itself) ends that; the states are tested as before.
    if (s_.rate_floor > 0) {
      const SparsityPattern& p = *cb_.pattern;
      for (int k = 0; k < ns; ++k)
        for (int q = p.row_ptr[k]; q < p.row_ptr[k + 1]; ++q)
          if (const int j = p.col[q]; j >= ns) {
            const double sc = std::abs(scales[j]);
            N_VGetArrayPointer(atol_)[j] =
                (s_.atol + s_.rate_floor * s_.rtol) * (sc > 0 && std::isfinite(sc) ? sc : 1.0);
          }
    }

    ida_ = IDACreate(ctx_);
    if (!ida_) return fail("IDACreate failed");
    void* m = ida_;
    if (!check("IDASetErrHandlerFn", IDASetErrHandlerFn(m, error_handler, &cb_))) return false;
    if (!check("IDASetUserData", IDASetUserData(m, &cb_))) return false;
    if (!check("IDAInit", IDAInit(m, residual_fn, t0_, yy_, yp_))) return false;
    if (!check("IDASVtolerances", IDASVtolerances(m, s_.rtol, atol_))) return false;
    if (!check("IDASetId", IDASetId(m, id_))) return false;
    if (!check("IDASetSuppressAlg", IDASetSuppressAlg(m, s_.suppress_alg ? SUNTRUE : SUNFALSE))) return false;
    if (!check("IDASetMaxOrd", IDASetMaxOrd(m, s_.max_order))) return false;
    if (!check("IDASetDeltaCjLSetup", IDASetDeltaCjLSetup(m, s_.delta_cj))) return false;
    if (!check("IDASetMaxNonlinIters", IDASetMaxNonlinIters(m, s_.max_nonlin_iters))) return false;
    if (!check("IDASetNonlinConvCoef", IDASetNonlinConvCoef(m, s_.nonlin_conv_coef))) return false;
    if (!check("IDASetInitStep", IDASetInitStep(m, s_.initial_step))) return false;
    if (!check("IDASetMaxStep", IDASetMaxStep(m, s_.max_step))) return false;
    // Without a floor, a model that fails just past some t makes IDA take steps that round to
    // zero progress until max_steps runs out; with one, it stops at once with a clear flag.
    const double hmin = s_.min_step > 0 ? s_.min_step
                                        : 4 * std::numeric_limits<double>::epsilon() *
                                              std::max({1.0, std::abs(t0_), std::abs(t_end_)});
    if (!check("IDASetMinStep", IDASetMinStep(m, hmin))) return false;

    if (s_.dense) {
      A_ = SUNDenseMatrix(n_, n_, ctx_);
      if (A_) LS_ = SUNLinSol_Dense(yy_, A_, ctx_);
    } else {
      A_ = SUNSparseMatrix(n_, n_, std::max(1, cb_.pattern->nnz()), CSR_MAT, ctx_);
      if (A_) {
        const SparsityPattern& p = *cb_.pattern;
        sunindextype* ptr = SUNSparseMatrix_IndexPointers(A_.get());
        sunindextype* idx = SUNSparseMatrix_IndexValues(A_.get());
        for (int i = 0; i <= p.rows; ++i) ptr[i] = p.row_ptr[i];
        for (int k = 0; k < p.nnz(); ++k) idx[k] = p.col[k];
        std::fill(SUNSparseMatrix_Data(A_.get()), SUNSparseMatrix_Data(A_.get()) + std::max(1, p.nnz()), 0.0);
        A_.get()->ops->zero = keep_structure;
      }
      if (A_) LS_ = new_klu_solver(ctx_, &work_);
    }
    if (!A_ || !LS_) return fail("creating the matrix or linear solver failed");
    if (!check("IDASetLinearSolver", IDASetLinearSolver(m, LS_, A_))) return false;
    if (!check("IDASetJacFn", IDASetJacFn(m, jacobian_fn))) return false;

    if (dae_.n_events() > 0) {
      if (!check("IDARootInit", IDARootInit(m, dae_.n_events(), root_fn))) return false;
      // A root function is legitimately zero right after on_event clamped w onto it.
      if (!check("IDASetNoInactiveRootWarn", IDASetNoInactiveRootWarn(m))) return false;
    }
    return true;
  }

  // After IDAInit/IDAReInit at t: sets the stop time of the segment and makes w consistent.
  bool start_segment(double t) {
    tstop_ = next_stop(t);
    if (!check("IDASetStopTime", IDASetStopTime(ida_, tstop_))) return false;
    cb_.t_last = tstop_ < t_end_ ? std::nextafter(tstop_, -std::numeric_limits<double>::infinity())
                                 : std::numeric_limits<double>::infinity();
    // tout1 only gives IDACalcIC the direction and a time scale (its Newton's pseudo-step is
    // 0.001 |tout1 - t|, bounded by the size of y'). The segment's end, not the next output
    // time: the work must not depend on how often the caller wants outputs. It differs from t
    // (next_stop returns a time after t + teps_, or t_end).
    double tout1 = tstop_;
    if (!(tout1 > t + teps_)) tout1 = t + 1e-3 * (t_end_ - t0_);
    ++work_.consistent_ic;
    int flag = IDACalcIC(ida_, IDA_YA_YDP_INIT, tout1);
    if (flag < 0) return fail_ida("IDACalcIC", flag, t);
    if (!check("IDAGetConsistentIC", IDAGetConsistentIC(ida_, yy_, yp_))) return false;
    // IDACalcIC (IDA_YA_YDP_INIT) leaves the algebraic components' y' as it found them, the
    // rates before the restart; IDA's first predictor and error test use them. After an input's
    // corner they are off by the jump, and at rtol 1e-10 the error test then drove h to hmin.
    if (s_.corner_rates && dae_.algebraic_rates(t, N_VGetArrayPointer(yy_), N_VGetArrayPointer(yp_))) {
      ++work_.corner_rates;
      if (!reinit(t)) return false;
    }
    copy_out();
    return true;
  }

  // IDAReInit at t from yy_, yp_, IDA's counters taken first (it zeroes them).
  bool reinit(double t) {
    harvest();
    if (!check("IDAReInit", IDAReInit(ida_, t, yy_, yp_))) return false;
    std::fill(std::begin(seen_), std::end(seen_), 0L);
    seen_nge_ = 0;
    return true;
  }

  bool restart(double t) {
    dae_.on_event(t, N_VGetArrayPointer(yy_));
    // IDAReInit zeroes IDA's counters, and the IDACalcIC that follows zeroes the linear solver's.
    if (!reinit(t)) return false;
    ++rep_.reinitialisations;
    steps_since_output_ = 0;
    return start_segment(t);
  }

  bool integrate() {
    double t = t0_;
    k_ = 1;
    if (!start_segment(t)) return false;
    dae_.on_output(t, N_VGetArrayPointer(yy_));

    while (t < t_end_ - teps_) {
      // One internal step per call (IDA_ONE_STEP), aimed at the segment's end; the outputs it
      // passed are interpolated afterwards. Aimed at each output time in IDA_NORMAL mode, as
      // before, the work depended on the output interval in three ways: every return at an
      // output time cost a root check over the piece since the last (IDARcheck3: an
      // interpolation of y and y', the root functions) and the interpolation of y and y'
      // there; after every (re-)initialisation IDA's first step, 0.001 |tout - t| bounded by
      // the size of y', was 100 times smaller at 1 ms outputs than at 0.1 s; and the root
      // search's brackets ended at output times, so the roots found moved by rounding, and
      // the steps after them with them. Now the steps, the roots and the solution do not
      // depend on the output interval.
      double tret = t;
      // tout only sets IDA's first step after a (re-)initialisation, 0.001 |tout - t| (bounded by
      // the size of y'): aimed at most 0.001 of the run ahead, not at the segment's end. Aimed
      // there, a long segment made that step 0.001 of it (5e-5 s after the shutdown's steady
      // tenth of a second), too large at the valve's corner for rtol 1e-10: ten error-test
      // failures, and the run stopped (IDA_ERR_FAIL at 2.05 s).
      const double aim = std::min(tstop_, t + 1e-3 * (t_end_ - t0_));
      const int flag = IDASolve(ida_, aim, &tret, yy_, yp_, IDA_ONE_STEP);
      if (flag < 0) return fail_ida("IDASolve", flag, tret);
      t = tret;
      rep_.t_reached = t;
      if (s_.step_limits && !count_step_limit()) return false;
      copy_out();
      // The output times this step passed lie within it, where IDA's interpolating polynomial
      // (of the order used) holds; only y is needed there.
      bool output = false;
      while (k_ <= n_out_ && output_time(k_) < t - teps_) {
        if (!check("IDAGetDky", IDAGetDky(ida_, output_time(k_), 0, out_))) return false;
        dae_.on_output(output_time(k_), N_VGetArrayPointer(out_));
        ++k_;
        output = true;
      }
      while (k_ <= n_out_ && output_time(k_) <= t + teps_) {
        dae_.on_output(t, N_VGetArrayPointer(yy_));
        ++k_;
        output = true;
      }
      // max_steps bounds the steps between two outputs (IDASetMaxNumSteps, which counts per
      // call, cannot in this mode).
      if (output) steps_since_output_ = 0;
      else if (++steps_since_output_ > s_.max_steps) {
        rep_.t_reached = t;
        return fail("IDASolve took max_steps = " + std::to_string(s_.max_steps) + " steps without reaching the next output time " +
                        time_text(output_time(k_)) + " (t = " + time_text(t) + ")",
                    Termination::MaxIterations);
      }
      if (flag == IDA_ROOT_RETURN) {
        if (++rep_.events > s_.max_events)
          return fail("more than max_events = " + std::to_string(s_.max_events) + " events by t = " + time_text(t),
                      Termination::MaxIterations);
        if (!restart(t)) return false;
      } else if (tstop_ < t_end_ && std::abs(t - tstop_) <= teps_) {
        if (!restart(t)) return false;
      }
    }
    rep_.t_reached = t;
    rep_.converged = true;
    rep_.conclude(Termination::Converged, "reached t_end = " + time_text(t_end_));
    return true;
  }

  // The component whose share of the step's error test is the largest: |local error estimate|
  // times its error weight (the test passes while the weighted RMS of these is at most 1).
  bool count_step_limit() {
    if (!check("IDAGetEstLocalErrors", IDAGetEstLocalErrors(ida_, ele_))) return false;
    if (!check("IDAGetErrWeights", IDAGetErrWeights(ida_, ewt_))) return false;
    const double* e = N_VGetArrayPointer(ele_);
    const double* wt = N_VGetArrayPointer(ewt_);
    int worst = 0;
    double largest = -1;
    for (int i = 0; i < n_; ++i)
      if (const double v = std::abs(e[i] * wt[i]); v > largest) {
        largest = v;
        worst = i;
      }
    double t = 0, h = 0;
    int order = 0;
    if (!check("IDAGetCurrentTime", IDAGetCurrentTime(ida_, &t)) || !check("IDAGetLastStep", IDAGetLastStep(ida_, &h)) ||
        !check("IDAGetLastOrder", IDAGetLastOrder(ida_, &order)))
      return false;
    work_.step_log.push_back({t, h, order, worst, largest});
    return true;
  }

  // Adds IDA's counters, less what was already added since the last (re-)initialisation.
  void harvest() {
    if (!ida_) return;
    long nst = 0, nre = 0, nje = 0, nni = 0, netf = 0, ncfn = 0, nge = 0;
    IDAGetNumSteps(ida_, &nst);
    IDAGetNumResEvals(ida_, &nre);
    IDAGetNumJacEvals(ida_, &nje);
    IDAGetNumNonlinSolvIters(ida_, &nni);
    IDAGetNumErrTestFails(ida_, &netf);
    IDAGetNumNonlinSolvConvFails(ida_, &ncfn);
    if (dae_.n_events() > 0) IDAGetNumGEvals(ida_, &nge);
    const long now[kCounters] = {nst, nre, nje, nni, netf, ncfn};
    int* dst[kCounters] = {&rep_.steps, &rep_.residual_evaluations, &rep_.jacobian_evaluations, &rep_.iterations,
                           &rep_.error_test_failures, &rep_.nonlinear_convergence_failures};
    for (int i = 0; i < kCounters; ++i) {
      *dst[i] += static_cast<int>(now[i] - seen_[i]);
      seen_[i] = now[i];
    }
    work_.root_evaluations += nge - seen_nge_;
    seen_nge_ = nge;
  }

  DaeSystem& dae_;
  const Settings& s_;
  double t0_, t_end_, dt_;
  std::vector<double>& w_;
  SolveReport& rep_;
  IdaWork& work_;

  int n_ = 0;
  double teps_ = 0, tstop_ = 0;
  long steps_since_output_ = 0;
  long long n_out_ = 1, k_ = 1;
  std::vector<double> breakpoints_;
  static constexpr int kCounters = 6;
  long seen_[kCounters] = {0, 0, 0, 0, 0, 0};
  long seen_nge_ = 0;

  Callbacks cb_;
  sundials::Context ctx_;
  sundials::Vector yy_, out_, yp_, id_, atol_;  // out_: interpolated outputs
  sundials::Vector ele_, ewt_;                  // step_limits only
  sundials::Matrix A_;
  sundials::LinearSolver LS_;
  IdaMemory ida_;
};

}  // namespace

SolveReport integrate_ida(DaeSystem& dae, double t0, double t_end, double output_interval, std::vector<double>& w,
                        const OptionMap& options, IdaWork* work) {
  const auto start = std::chrono::steady_clock::now();
  const Settings s = read_settings(options);
  SolveReport rep;
  IdaWork counted;
  {
    Run run(dae, s, t0, t_end, output_interval, w, rep, counted);
    run.execute();
  }
  if (work) *work = counted;
  rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

}  // namespace lpesim::solvers
