#include "solvers/backends/sparse_lu.hpp"

#include <klu.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "solvers/backends/klu_replay.hpp"

namespace lpesim::solvers {

namespace {
// Index of entry (row, c) in the compressed column-major A (which must hold it).
int value_index(const Eigen::SparseMatrix<double>& A, int row, int c) {
  const int* rows = A.innerIndexPtr();
  const int* b = rows + A.outerIndexPtr()[c];
  const int* e = rows + A.outerIndexPtr()[c + 1];
  return static_cast<int>(std::lower_bound(b, e, row) - rows);
}

std::string klu_status_words(int status) {
  switch (status) {
    case KLU_OK: return "ok";
    case KLU_SINGULAR: return "singular";
    case KLU_OUT_OF_MEMORY: return "out of memory";
    case KLU_INVALID: return "invalid matrix";
    case KLU_TOO_LARGE: return "integer overflow";
    default: return "status " + std::to_string(status);
  }
}
}  // namespace

// KLU's handles, each freed by its own klu_free_* (with the Common it was made with, which is
// why Klu lives behind a pointer: the deleters hold &common).
// KLU's long-index interface (klu_l_*), whose factorisation KluReplay reads: the pattern's
// indices are copied to longs once per build.
struct SparseJacobianLU::Klu {
  struct FreeSymbolic {
    klu_l_common* c;
    void operator()(klu_l_symbolic* s) const { klu_l_free_symbolic(&s, c); }
  };
  struct FreeNumeric {
    klu_l_common* c;
    void operator()(klu_l_numeric* s) const { klu_l_free_numeric(&s, c); }
  };
  klu_l_common common;
  std::unique_ptr<klu_l_symbolic, FreeSymbolic> symbolic{nullptr, FreeSymbolic{&common}};
  std::unique_ptr<klu_l_numeric, FreeNumeric> numeric{nullptr, FreeNumeric{&common}};
  std::vector<long> ap, ai;            // A_'s column pointers and row indices, as KLU's longs
  // From the first refactorisation after a klu_factor to the next klu_factor, the
  // refactorisations, their pivot growth and the solves are KLU's operations replayed
  // (klu_replay.hpp, its divisions by multiplications with reciprocals); before it, and where it
  // cannot be built, KLU's.
  KluReplay replay;
  bool replay_refused = false;         // KluReplay::build failed on this klu_factor's objects
  std::string analyze_error;           // non-empty: klu_analyze failed on this pattern
  std::vector<unsigned char> live;     // entry k nonzero at the last fresh factorisation; empty: none usable
  double fresh_growth = 0;             // klu_rgrowth of the last fresh factorisation
  std::vector<double> rhs;
  Klu() {
    klu_l_defaults(&common);
    // Plain partial pivoting (the largest entry of the column), not KLU's default preference for
    // the diagonal down to 1e-3 of the largest: BTF's diagonal is a structural matching, not a
    // numerical one, and with 1e-3 a row-permuted, diagonally dominant random matrix solved 1e-10
    // away from a dense LU (tests/solvers/sparse_lu_test.cpp).
    common.tol = 1.0;
  }
  Klu(const Klu&) = delete;
  Klu& operator=(const Klu&) = delete;
};

SparseJacobianLU::SparseJacobianLU(Method m) : method_(m) {}
SparseJacobianLU::~SparseJacobianLU() = default;
SparseJacobianLU::SparseJacobianLU(SparseJacobianLU&&) noexcept = default;
SparseJacobianLU& SparseJacobianLU::operator=(SparseJacobianLU&&) noexcept = default;

void SparseJacobianLU::set_method(Method m) {
  if (m == method_) return;
  method_ = m;
  analyzed_ = false;
  n_ = 0;
  klu_.reset();
  eigen_.reset();
}

void SparseJacobianLU::build(const SparsityPattern& p, bool with_diagonal) {
  const int n = p.rows;
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(p.nnz() + (with_diagonal ? n : 0));
  for (int i = 0; i < n; ++i)
    for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) t.emplace_back(i, p.col[k], 0.0);
  if (with_diagonal)
    for (int i = 0; i < n; ++i) t.emplace_back(i, i, 0.0);
  A_.resize(n, n);
  A_.setFromTriplets(t.begin(), t.end());  // merges duplicated entries (and a diagonal already in p)
  A_.makeCompressed();
  pos_.assign(p.nnz(), 0);
  for (int i = 0; i < n; ++i)
    for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) pos_[k] = value_index(A_, i, p.col[k]);
  diag_pos_.clear();
  if (with_diagonal) {
    diag_pos_.resize(n);
    for (int i = 0; i < n; ++i) diag_pos_[i] = value_index(A_, i, i);
  }
  n_ = n;
  b_.resize(n);
  x_.resize(n);
  ++counts_.analyses;
  if (method_ == Method::Klu) {
    klu_ = std::make_unique<Klu>();
    klu_->ap.assign(A_.outerIndexPtr(), A_.outerIndexPtr() + n + 1);
    klu_->ai.assign(A_.innerIndexPtr(), A_.innerIndexPtr() + A_.nonZeros());
    klu_->symbolic.reset(klu_l_analyze(n, klu_->ap.data(), klu_->ai.data(), &klu_->common));
    if (!klu_->symbolic) klu_->analyze_error = "klu_analyze: " + klu_status_words(klu_->common.status);
    klu_->rhs.resize(n);
  } else {
    eigen_ = std::make_unique<Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>>>();
    eigen_->analyzePattern(A_);  // sets no status (info() is only meaningful after factorize)
  }
  analyzed_ = true;
}

bool SparseJacobianLU::factorize(const double* csr_values, double shift, std::string& why) {
  if (!analyzed_) {
    why = "no pattern analysed";
    return false;
  }
  if (shift != 0.0 && diag_pos_.empty()) {
    why = "diagonal shift on a matrix built without the diagonal";
    return false;
  }
  double* v = A_.valuePtr();
  const int nz = static_cast<int>(A_.nonZeros());
  std::fill(v, v + nz, 0.0);
  for (size_t k = 0; k < pos_.size(); ++k) v[pos_[k]] += csr_values[k];
  if (shift != 0.0)
    for (int p : diag_pos_) v[p] += shift;
  for (int k = 0; k < nz; ++k)
    if (!std::isfinite(v[k])) {
      why = "matrix entry " + std::to_string(k) + " not finite";
      if (klu_) klu_->live.clear(), klu_->numeric.reset();  // the factors of before are not this matrix's
      return false;
    }
  return method_ == Method::Klu ? factorize_klu(why) : factorize_eigen(why);
}

bool SparseJacobianLU::factorize_eigen(std::string& why) {
  ++counts_.fresh;
  eigen_->factorize(A_);
  if (eigen_->info() != Eigen::Success) {
    why = "Eigen::SparseLU: " + eigen_->lastErrorMessage();
    return false;
  }
  return true;
}

bool SparseJacobianLU::factorize_klu(std::string& why) {
  Klu& k = *klu_;
  if (!k.symbolic) {
    why = k.analyze_error;
    return false;
  }
  long* Ap = k.ap.data();
  long* Ai = k.ai.data();
  double* Ax = A_.valuePtr();
  const int nz = static_cast<int>(A_.nonZeros());
  // klu_refactor keeps the pivot sequence: only on the nonzeros the fresh factorisation saw.
  bool same = k.numeric && static_cast<int>(k.live.size()) == nz;
  for (int e = 0; same && e < nz; ++e) same = (Ax[e] != 0.0) == (k.live[e] != 0);
  if (same) {
    // The replay is read at the first refactorisation on a pivot order, not at its klu_factor:
    // a factorisation solved once and dropped (IDA's corner rates, one per restart) does not pay
    // for the reading.
    if (!k.replay.built() && !k.replay_refused) {
      std::string unused;  // a replay that cannot be built leaves the work to KLU, only slower
      k.replay_refused = !k.replay.build(k.symbolic.get(), k.numeric.get(), &k.common, n_, Ap, Ai, unused);
    }
    const bool sound =
        k.replay.built()
            ? k.replay.refactor(Ax) && k.replay.rgrowth(Ax) >= kMinGrowthRatio * k.fresh_growth
            : klu_l_refactor(Ap, Ai, Ax, k.symbolic.get(), k.numeric.get(), &k.common) && k.common.status == KLU_OK &&
                  klu_l_rgrowth(Ap, Ai, Ax, k.symbolic.get(), k.numeric.get(), &k.common) &&
                  k.common.rgrowth >= kMinGrowthRatio * k.fresh_growth;
    if (sound) {
      ++counts_.refactors;
      return true;
    }
    ++counts_.rejected;
  }
  ++counts_.fresh;
  k.live.clear();
  k.replay.invalidate();
  k.numeric.reset();  // before klu_factor: at most one numeric object alive
  k.numeric.reset(klu_l_factor(Ap, Ai, Ax, k.symbolic.get(), &k.common));
  if (!k.numeric || k.common.status != KLU_OK) {
    k.numeric.reset();
    why = "KLU: " + klu_status_words(k.common.status);
    if (k.common.status == KLU_SINGULAR && k.common.singular_col >= 0 && k.common.singular_col < n_)
      why += " (zero pivot in column " + std::to_string(k.common.singular_col) + ")";
    return false;
  }
  klu_l_rgrowth(Ap, Ai, Ax, k.symbolic.get(), k.numeric.get(), &k.common);
  k.fresh_growth = std::isfinite(k.common.rgrowth) ? k.common.rgrowth : 0.0;
  k.live.resize(nz);
  for (int e = 0; e < nz; ++e) k.live[e] = Ax[e] != 0.0;
  k.replay_refused = false;
  return true;
}

void SparseJacobianLU::solve(const double* b, double* x) {
  const int n = n_;
  if (method_ == Method::Klu) {
    Klu& k = *klu_;
    if (!k.numeric) {  // no usable factorisation: say so in the result, which callers check
      std::fill(x, x + n, std::nan(""));
      return;
    }
    if (k.replay.built()) {
      k.replay.solve(b, x);
      return;
    }
    std::copy(b, b + n, k.rhs.begin());
    klu_l_solve(k.symbolic.get(), k.numeric.get(), n, 1, k.rhs.data(), &k.common);
    std::copy(k.rhs.begin(), k.rhs.end(), x);
    return;
  }
  for (int i = 0; i < n; ++i) b_[i] = b[i];
  x_ = eigen_->solve(b_);
  for (int i = 0; i < n; ++i) x[i] = x_[i];
}

OptionDoc sparse_lu_option_doc(const std::string& def) {
  return choice_option("linear_solver", def, {"klu", "eigen"},
                       "sparse LU of the Jacobian: klu (SuiteSparse KLU: symbolic analysis once per pattern, "
                       "klu_refactor while the nonzeros stay the same and the pivots stay good) or eigen "
                       "(Eigen::SparseLU, a numeric factorisation every time)");
}

SparseJacobianLU::Method sparse_lu_method(const OptionValues& o) {
  return o.text("linear_solver") == "eigen" ? SparseJacobianLU::Method::Eigen : SparseJacobianLU::Method::Klu;
}

}  // namespace lpesim::solvers
