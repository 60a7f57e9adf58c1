#pragma once
// KLU's numeric refactorisation and its solves, replayed as flat index programs.
//
// A klu_l_factor fixes a pivot order and the patterns of L, U and the off-diagonal blocks. On
// that order klu_l_refactor, klu_l_tsolve and klu_l_solve (nrhs 1) are fixed sequences of floating-point
// operations on fixed positions; KLU interprets them anew at every call, walking its blocks,
// its packed per-column index/value records and its workspace, and recomputing the row scales
// through klu_l_scale's input checks. KluReplay reads the sequences once, after the
// factorisation (klu_l_extract), and replays them: the same operations on the same operands in
// the same order (SuiteSparse 5.12's klu_refactor.c, klu_scale.c with scale = 2,
// klu_diagnostics.c's klu_rcond and klu_rgrowth, klu_tsolve.c and klu_solve.c, klu.c's utsolve,
// ltsolve, usolve and lsolve), with one difference: where KLU divides by a row scale or by a
// pivot, the replay multiplies by its reciprocal, computed once per factorisation. A solve
// divided by each of the 203 pivots and row scales of the engine's DAE, 400 divisions, which
// were a fifth of its time (the refactorisations' divisions a third of theirs); a
// multiplication by a reciprocal rounds twice, so the factors and the solutions differ from
// KLU's in the last bits. The factors build() takes are KLU's own; the reciprocal condition
// estimate and the pivot growth are computed as KLU computes them, on the replay's factors.
// tests/solvers/klu_replay_test.cpp checks all of it against KLU itself.
//
// The IDA back end uses it for every factorisation on an old pivot order and for every solve
// (where KLU's refactorisations and solves were a third of a start-up's instructions), and so
// does SparseJacobianLU (newton, broyden, ptc, homotopy), with klu_solve's and klu_rgrowth's
// replays.
#include <klu.h>

#include <string>
#include <vector>

namespace lpesim::solvers {

class KluReplay {
 public:
  // Reads the programs from a successful klu_l_factor (numeric, on symbolic) of the n x n CSC
  // matrix (ptr, idx), and takes that factorisation's values. common must hold the options the
  // factorisation ran with: the replay knows max-row scaling (scale 2) only. False, with why,
  // when the objects are not what the replay knows (it is then empty). A factorisation with the
  // pivot order and patterns of one of the last kCachedPrograms + 1 structures reuses its programs.
  bool build(klu_l_symbolic* symbolic, klu_l_numeric* numeric, klu_l_common* common, long n, const long* ptr,
             const long* idx, std::string& why);
  bool built() const { return built_; }
  // Not built, until the next build; the programs read so far are kept for it.
  void invalidate() { built_ = false; }
  // Not built, and nothing kept (for another pattern).
  void clear();

  // klu_l_refactor on the CSC values (the pattern build saw): false where it would be, at an
  // exactly zero pivot of a block larger than one (the factors are then not usable).
  bool refactor(const double* values);
  // klu_l_rcond of the current factors: the smallest over the largest |U_kk|, 0 for a zero or
  // NaN pivot (or a NaN or zero ratio).
  double rcond() const;
  // klu_l_tsolve with one right-hand side: x solves M^T x = b for the CSC matrix M (for a CSR
  // matrix A given to KLU as the CSC of A^T: A x = b). b and x may be the same array.
  void tsolve(const double* b, double* x);
  // klu_l_solve with one right-hand side: x solves M x = b. b and x may be the same array.
  void solve(const double* b, double* x);
  // klu_l_rgrowth of the current factors of the CSC values the last refactor (or the build's
  // factorisation) had: the smallest over the blocks larger than one of min_j max|scaled A(:,j)|
  // / max|U(:,j)|, and 1 without such blocks.
  double rgrowth(const double* values) const;

  long size() const { return n_; }
  long eliminations() const { return static_cast<long>(p_.elim.size()); }  // multiply-subtracts per refactor
  long programs_read() const { return programs_read_; }  // builds that found no program of their structure

 private:
  bool read_programs(const long* ptr, const long* idx, std::string& why);
  void invert_row_scales();  // inv_rs_ from rs_
  void invert_pivots();      // inv_diag_ from the factors' diagonal

  // What one pivot order's replay reads and runs.
  struct Program {
    std::vector<long> key;  // the structure it is of: the input pattern, the permutations, the
                            // blocks and the factors' patterns (from klu_l_extract)
    // Factor values: per column k, its off-diagonal entries (KLU's Offx order), off_cnt[k] of
    // them, then the strict upper entries of U (KLU's order), at [fwd_ptr[k], fwd_ptr[k + 1]);
    // then U's diagonal at diag + k; then the strict lower entries of L at [l_ptr[k], l_ptr[k + 1]).
    std::vector<double> store;
    int diag = 0;
    std::vector<int> fwd_ptr, off_cnt, fwd_x;  // fwd_x: the pivotal row each forward entry multiplies
    std::vector<int> l_ptr, l_x;               // l_x[slot]: the pivotal row of the L entry there
    std::vector<int> blocks;                   // block boundaries (KLU's R), nblocks + 1
    // The transposed solve's schedule: runs of U^T rows [a, b) (b > a), or, for a block larger
    // than one (b < a), its L^T rows from a - 1 down to b.
    std::vector<int> runs;
    std::vector<int> q, pnum;  // column permutation; final row permutation
    // The scatter: input entry p goes to store[dest[p]], divided by rs_[row[p]].
    std::vector<int> dest, row;
    std::vector<int> fill;  // the slots no input entry lands on, zeroed before each scatter
    // The elimination, column by column of the blocks larger than one: steps holds per U entry
    // (u slot, first L slot of its column, L count) and per column end (-1 - diag slot, first L
    // slot, L count); elim holds the target slots of each L entry.
    std::vector<int> steps, elim;
    // klu_rgrowth's reading: per column k of a block larger than one (grow_col), its input
    // entries inside the block, grow_p[grow_ptr[j]..grow_ptr[j + 1]); grow_end[j]: k ends a block.
    std::vector<int> grow_col, grow_ptr, grow_p;
    std::vector<char> grow_end;
  };
  Program p_;  // the active one (empty key: none)
  // The programs of structures met before, kept to swap in: IDA's fresh factorisations after
  // each restart return to a few pivot orders (on the engine, 25 orders in 62 factorisations).
  static constexpr size_t kCachedPrograms = 8;
  std::vector<Program> cache_;
  size_t cache_next_ = 0;  // the slot the next program read replaces, once the cache is full

  bool built_ = false;
  long n_ = 0;
  long programs_read_ = 0;
  // What klu_l_extract gives.
  struct Extracted {
    std::vector<long> Lp, Li, Up, Ui, Fp, Fi, P, Q, R;
    std::vector<double> Lx, Ux, Fx, Rs;
  } ex_;
  std::vector<double> rs_;  // row scales, original order
  // Their reciprocals, and those of U's diagonal: the replay multiplies where KLU divides.
  std::vector<double> inv_rs_, inv_diag_;
  std::vector<double> x_;   // the solve's workspace
};

}  // namespace lpesim::solvers
