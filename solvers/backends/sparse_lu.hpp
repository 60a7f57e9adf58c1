#pragma once
// A sparse LU of a Jacobian given in a SparsityPattern's CSR order, used by the newton, broyden,
// ptc and homotopy back ends. Two methods behind the one interface:
//
//  - Klu (the default): SuiteSparse's KLU (BTF, then AMD on each diagonal block, partial
//    pivoting: tol 1, the largest entry of each column). klu_analyze runs once per pattern (build). The pattern is the union over
//    the model's modes, and the block triangular form of the union holds for every mode's subset
//    of it, so one symbolic analysis serves every mode. klu_factor (a fresh pivot sequence) runs
//    the first time, whenever the set of exactly-nonzero entries differs from the one the last
//    fresh factorisation saw (a mode change: an old pivot may now be an exact zero), and whenever
//    a klu_refactor fails (status not KLU_OK) or comes out with poor pivots (its reciprocal pivot
//    growth below kMinGrowthRatio times the fresh one's). Every other factorisation is
//    klu_refactor (the old pivot sequence, no search): the cheap case of Newton iterations on one
//    mode. counts() says how often each happened. From the first refactorisation on a pivot
//    order, the refactorisations, their pivot growth and the solves are KLU's operations replayed
//    by KluReplay (klu_replay.hpp), with its divisions as multiplications by reciprocals: KLU's
//    results to the last bits (KLU's long-index interface, klu_l_*).
//  - Eigen: Eigen::SparseLU (COLAMD), analyzePattern once per pattern, factorize per Jacobian:
//    the previous method, kept as the `linear_solver = eigen` option and as a cross-check.
//
// The CSR values are scattered into a fixed compressed-column matrix. Built with with_diagonal,
// the matrix also holds every diagonal entry (an explicit zero where the pattern has none), so
// that factorize() can add a shift s I: the matrix J + s I of pseudo-transient continuation.
// Without it the stored pattern is exactly the model's, and a nonzero shift is refused.
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

#include <memory>
#include <string>
#include <vector>

#include "solvers/algebraic_system.hpp"
#include "solvers/options.hpp"

namespace lpesim::solvers {

class SparseJacobianLU {
 public:
  enum class Method { Klu, Eigen };
  struct Counts {
    long analyses = 0;   // klu_analyze / analyzePattern
    long fresh = 0;      // klu_factor (Eigen: every factorize)
    long refactors = 0;  // klu_refactor accepted
    long rejected = 0;   // klu_refactor failed or with poor pivots, redone by klu_factor
  };
  // A refactorisation whose reciprocal pivot growth (klu_rgrowth) falls below this times that of
  // the last fresh factorisation is redone fresh: partial pivoting chose the old pivots for
  // other values, and a thousandfold growth means they no longer fit.
  static constexpr double kMinGrowthRatio = 1e-3;

  explicit SparseJacobianLU(Method m = Method::Klu);
  ~SparseJacobianLU();
  SparseJacobianLU(SparseJacobianLU&&) noexcept;
  SparseJacobianLU& operator=(SparseJacobianLU&&) noexcept;
  SparseJacobianLU(const SparseJacobianLU&) = delete;
  SparseJacobianLU& operator=(const SparseJacobianLU&) = delete;

  // The method for the next build (a built pattern is dropped).
  void set_method(Method m);
  Method method() const { return method_; }

  // p must be a valid n x n pattern (ScaledUnknowns::bind checks it); duplicated entries are merged.
  void build(const SparsityPattern& p, bool with_diagonal = false);

  // Factorises J (csr_values in the pattern's order) plus shift on the diagonal. False, with the
  // reason in why, if no pattern was built, the shift is nonzero on a matrix built without the
  // diagonal, or the factorisation fails (structurally or numerically singular).
  bool factorize(const double* csr_values, std::string& why) { return factorize(csr_values, 0.0, why); }
  bool factorize(const double* csr_values, double shift, std::string& why);

  // x = A^-1 b with the last successful factorisation (x may be non-finite for a near-singular
  // matrix; b and x may be the same array). Not to be called after a failed factorize.
  void solve(const double* b, double* x);

  int size() const { return n_; }
  bool has_diagonal() const { return !diag_pos_.empty(); }
  const Counts& counts() const { return counts_; }

 private:
  struct Klu;  // KLU's handles (sparse_lu.cpp: klu.h stays out of this header)
  bool factorize_klu(std::string& why);
  bool factorize_eigen(std::string& why);

  Method method_;
  int n_ = 0;
  Eigen::SparseMatrix<double> A_;  // compressed columns, the values scattered from the CSR
  std::vector<int> pos_;           // CSR entry k -> index in A_'s values
  std::vector<int> diag_pos_;      // row i -> index of (i, i) in A_'s values (with_diagonal only)
  bool analyzed_ = false;
  Counts counts_;
  std::unique_ptr<Klu> klu_;
  std::unique_ptr<Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>>> eigen_;
  Eigen::VectorXd b_, x_;
};

// The `linear_solver` option of the back ends on SparseJacobianLU (klu | eigen), declared once;
// def is the back end's default.
OptionDoc sparse_lu_option_doc(const std::string& def = "klu");
SparseJacobianLU::Method sparse_lu_method(const OptionValues& o);

}  // namespace lpesim::solvers
