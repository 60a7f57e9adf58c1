#include "solvers/backends/klu_replay.hpp"

#include <algorithm>
#include <climits>
#include <cmath>

// The replay rounds as KLU does, one rounding per multiply and per subtract, never a fused
// multiply-add (Debian's libklu is built for baseline x86-64, without FMA), so that it differs
// from KLU by the reciprocals' roundings only.
#pragma GCC optimize("fp-contract=off")

namespace lpesim::solvers {

void KluReplay::clear() {
  built_ = false;
  n_ = 0;
  p_ = Program();
  cache_.clear();
  cache_next_ = 0;
}

bool KluReplay::build(klu_l_symbolic* symbolic, klu_l_numeric* numeric, klu_l_common* common, long n,
                      const long* ptr, const long* idx, std::string& why) {
  built_ = false;
  auto fail = [&](const std::string& what) {
    clear();
    why = "KLU replay: " + what;
    return false;
  };
  if (!symbolic || !numeric || !common || n <= 0 || !ptr || !idx) return fail("no factorisation");
  if (symbolic->n != n || numeric->n != n) return fail("the factorisation is of another size");
  if (common->scale != 2 || !numeric->Rs) return fail("only KLU's max-row scaling (scale 2) is replayed");
  const long nb = symbolic->nblocks, lnz = numeric->lnz, unz = numeric->unz, nzoff = numeric->nzoff;
  const long nz = ptr[n];
  if (n > INT_MAX / 4 || nz > INT_MAX / 4 || lnz + unz + nzoff > INT_MAX / 4) return fail("too large");

  Extracted& e = ex_;
  e.Lp.resize(n + 1), e.Li.resize(lnz), e.Lx.resize(lnz), e.Up.resize(n + 1), e.Ui.resize(unz), e.Ux.resize(unz);
  e.Fp.resize(n + 1), e.Fi.resize(std::max(nzoff, 1L)), e.Fx.resize(std::max(nzoff, 1L));
  e.P.resize(n), e.Q.resize(n), e.R.resize(nb + 1), e.Rs.resize(n);
  if (!klu_l_extract(numeric, symbolic, e.Lp.data(), e.Li.data(), e.Lx.data(), e.Up.data(), e.Ui.data(), e.Ux.data(),
                     e.Fp.data(), e.Fi.data(), e.Fx.data(), e.P.data(), e.Q.data(), e.Rs.data(), e.R.data(), common))
    return fail("klu_l_extract failed");

  // The structure: the input pattern, the permutations, the blocks and the factors' patterns.
  // The same as at the last reading: the programs stand, only the values are new.
  std::vector<long> key;
  key.reserve(p_.key.size());
  key.push_back(n);
  key.push_back(nzoff);
  for (const std::vector<long>* v : {&e.Lp, &e.Li, &e.Up, &e.Ui, &e.Fp, &e.Fi, &e.P, &e.Q, &e.R}) {
    key.push_back(static_cast<long>(v->size()));
    key.insert(key.end(), v->begin(), v->end());
  }
  key.insert(key.end(), ptr, ptr + n + 1);
  key.insert(key.end(), idx, idx + nz);
  if (key != p_.key) {
    auto hit = std::find_if(cache_.begin(), cache_.end(), [&](const Program& p) { return p.key == key; });
    if (hit != cache_.end()) {
      std::swap(p_, *hit);  // the active program goes where the one found was
    } else {
      if (!p_.key.empty()) {  // keep the active one
        if (cache_.size() < kCachedPrograms) {
          cache_.push_back(std::move(p_));
        } else {
          std::swap(p_, cache_[cache_next_]);  // its storage is reused by the reading
          cache_next_ = (cache_next_ + 1) % kCachedPrograms;
        }
      }
      p_.key.clear();
      if (!read_programs(ptr, idx, why)) return fail(why);
      p_.key = std::move(key);
      ++programs_read_;
    }
  }
  n_ = n;
  rs_.resize(n);
  x_.resize(n);

  // The factorisation's values, into the replay's layout.
  double* st = p_.store.data();
  long f = 0;
  for (long k = 0; k < n; ++k) {
    for (long p = e.Fp[k]; p < e.Fp[k + 1]; ++p) st[f++] = e.Fx[p];
    for (long p = e.Up[k]; p < e.Up[k + 1] - 1; ++p) st[f++] = e.Ux[p];
    st[p_.diag + k] = e.Ux[e.Up[k + 1] - 1];
    double* l = st + p_.l_ptr[k];
    for (long p = e.Lp[k] + 1; p < e.Lp[k + 1]; ++p) *l++ = e.Lx[p];
  }
  for (long k = 0; k < n; ++k) rs_[e.P[k]] = e.Rs[k];  // KLU keeps them in pivotal order
  invert_row_scales();
  invert_pivots();
  built_ = true;
  return true;
}

bool KluReplay::read_programs(const long* ptr, const long* idx, std::string& why) {
  const Extracted& e = ex_;
  const long n = static_cast<long>(e.P.size()), nb = static_cast<long>(e.R.size()) - 1;
  const long nzoff = e.Fp[n], nz = ptr[n];
  auto fail = [&](const std::string& what) {
    why = what;
    return false;
  };
  // Per column: its off-diagonal entries, U's strict entries (U's diagonal comes last in its
  // column), L's strict entries (L's unit diagonal comes first).
  long nfwd = 0, nl = 0;
  for (long k = 0; k < n; ++k) {
    if (e.Up[k + 1] <= e.Up[k] || e.Ui[e.Up[k + 1] - 1] != k)
      return fail("U's column " + std::to_string(k) + " does not end on its diagonal");
    if (e.Lp[k + 1] <= e.Lp[k] || e.Li[e.Lp[k]] != k)
      return fail("L's column " + std::to_string(k) + " does not start on its diagonal");
    nfwd += (e.Fp[k + 1] - e.Fp[k]) + (e.Up[k + 1] - e.Up[k] - 1);
    nl += e.Lp[k + 1] - e.Lp[k] - 1;
  }
  p_.diag = static_cast<int>(nfwd);
  p_.store.assign(static_cast<size_t>(nfwd + n + nl), 0.0);
  p_.fwd_ptr.assign(n + 1, 0);
  p_.off_cnt.assign(n, 0);
  p_.fwd_x.assign(nfwd, 0);
  p_.l_ptr.assign(n + 1, 0);
  p_.l_x.assign(p_.store.size(), -1);
  long f = 0, l = nfwd + n;
  for (long k = 0; k < n; ++k) {
    p_.fwd_ptr[k] = static_cast<int>(f);
    p_.off_cnt[k] = static_cast<int>(e.Fp[k + 1] - e.Fp[k]);
    for (long p = e.Fp[k]; p < e.Fp[k + 1]; ++p) p_.fwd_x[f++] = static_cast<int>(e.Fi[p]);
    for (long p = e.Up[k]; p < e.Up[k + 1] - 1; ++p) p_.fwd_x[f++] = static_cast<int>(e.Ui[p]);
    p_.l_ptr[k] = static_cast<int>(l);
    for (long p = e.Lp[k] + 1; p < e.Lp[k + 1]; ++p) p_.l_x[l++] = static_cast<int>(e.Li[p]);
  }
  p_.fwd_ptr[n] = static_cast<int>(f);
  p_.l_ptr[n] = static_cast<int>(l);
  p_.blocks.assign(e.R.begin(), e.R.end());

  // The solve's runs: U^T rows run on across single blocks; a larger block's L^T rows follow
  // its U^T rows.
  p_.runs.clear();
  int run_start = 0;
  for (long b = 0; b < nb; ++b) {
    const int k1 = static_cast<int>(e.R[b]), k2 = static_cast<int>(e.R[b + 1]);
    if (k2 - k1 > 1) {
      p_.runs.insert(p_.runs.end(), {run_start, k2, k2, k1});
      run_start = k2;
    }
  }
  if (run_start < n) p_.runs.insert(p_.runs.end(), {run_start, static_cast<int>(n)});

  p_.q.assign(e.Q.begin(), e.Q.end());
  p_.pnum.assign(e.P.begin(), e.P.end());
  std::vector<long> pinv(n, -1);
  for (long k = 0; k < n; ++k) {
    if (e.P[k] < 0 || e.P[k] >= n || pinv[e.P[k]] >= 0) return fail("the row permutation is not one");
    pinv[e.P[k]] = k;
  }

  // where[row] = the slot of (row, k) in column k's factor values while column k is read.
  std::vector<int> where(n, -1);
  auto mark = [&](long k, bool on) {
    for (int s = p_.fwd_ptr[k] + p_.off_cnt[k]; s < p_.fwd_ptr[k + 1]; ++s) where[p_.fwd_x[s]] = on ? s : -1;
    where[k] = on ? p_.diag + static_cast<int>(k) : -1;
    for (int s = p_.l_ptr[k]; s < p_.l_ptr[k + 1]; ++s) where[p_.l_x[s]] = on ? s : -1;
  };
  // The scatter (klu_refactor.c's, column by column in the pivot order) and the elimination.
  p_.dest.assign(nz, -1);
  p_.row.assign(nz, 0);
  p_.steps.clear();
  p_.elim.clear();
  p_.grow_col.clear();
  p_.grow_ptr.assign(1, 0);
  p_.grow_p.clear();
  p_.grow_end.clear();
  long poff = 0;
  for (long b = 0; b < nb; ++b) {
    const long k1 = e.R[b], k2 = e.R[b + 1];
    for (long k = k1; k < k2; ++k) {
      mark(k, true);
      const long col = e.Q[k];
      for (long p = ptr[col]; p < ptr[col + 1]; ++p) {
        const long oldrow = idx[p];
        if (oldrow < 0 || oldrow >= n) return fail("row index out of range");
        p_.row[p] = static_cast<int>(oldrow);
        if (pinv[oldrow] - k1 < 0 && poff < nzoff) {
          if (poff < e.Fp[k] || poff >= e.Fp[k + 1] || e.Fi[poff] != pinv[oldrow])
            return fail("an off-diagonal entry is not where KLU keeps it");
          p_.dest[p] = p_.fwd_ptr[k] + static_cast<int>(poff - e.Fp[k]);
          ++poff;
        } else {
          p_.dest[p] = where[pinv[oldrow]];
          if (p_.dest[p] < 0) return fail("an entry of column " + std::to_string(col) + " is outside its factor's pattern");
          if (k2 - k1 > 1) p_.grow_p.push_back(static_cast<int>(p));
        }
      }
      if (k2 - k1 > 1) {
        p_.grow_col.push_back(static_cast<int>(k));
        p_.grow_ptr.push_back(static_cast<int>(p_.grow_p.size()));
        p_.grow_end.push_back(k + 1 == k2);
        for (int s = p_.fwd_ptr[k] + p_.off_cnt[k]; s < p_.fwd_ptr[k + 1]; ++s) {
          const int j = p_.fwd_x[s];
          const int lb = p_.l_ptr[j], cnt = p_.l_ptr[j + 1] - lb;
          if (cnt == 0) continue;
          p_.steps.insert(p_.steps.end(), {s, lb, cnt});
          for (int t = lb; t < lb + cnt; ++t) {
            const int target = where[p_.l_x[t]];
            if (target < 0) return fail("an update of column " + std::to_string(k) + " falls outside its pattern");
            p_.elim.push_back(target);
          }
        }
        p_.steps.insert(p_.steps.end(), {-1 - (p_.diag + static_cast<int>(k)), p_.l_ptr[k], p_.l_ptr[k + 1] - p_.l_ptr[k]});
      }
      mark(k, false);
    }
  }
  if (poff != nzoff) return fail("the off-diagonal entries do not add up");
  // The slots no input entry lands on (fill-in): zero before every scatter, as KLU's workspace is.
  std::vector<char> hit(p_.store.size(), 0);
  for (int d : p_.dest) hit[d] = 1;
  p_.fill.clear();
  for (size_t s = 0; s < hit.size(); ++s)
    if (!hit[s]) p_.fill.push_back(static_cast<int>(s));
  return true;
}

bool KluReplay::refactor(const double* values) {
  const int n = static_cast<int>(n_);
  double* __restrict rs = rs_.data();
  double* __restrict st = p_.store.data();
  // klu_scale, scale 2: the largest magnitude of each row of M, 1 for an empty or zero row.
  std::fill(rs, rs + n, 0.0);
  const int nz = static_cast<int>(p_.dest.size());
  const int* __restrict row = p_.row.data();
  for (int p = 0; p < nz; ++p) {
    const double a = std::fabs(values[p]);
    double& r = rs[row[p]];
    r = r > a ? r : a;
  }
  for (int i = 0; i < n; ++i)
    if (rs[i] == 0.0) rs[i] = 1.0;
  invert_row_scales();
  const double* __restrict inv_rs = inv_rs_.data();
  for (int s : p_.fill) st[s] = 0.0;
  const int* __restrict dest = p_.dest.data();
  for (int p = 0; p < nz; ++p) st[dest[p]] = values[p] * inv_rs[row[p]];
  // Column by column: every U entry u (final when reached) updates the column's entries under
  // the L column it multiplies; then the pivot, and L's column divided by it.
  const int* s = p_.steps.data();
  const int* const end = s + p_.steps.size();
  const int* __restrict e = p_.elim.data();
  for (; s < end; s += 3) {
    const int a = s[0], lb = s[1], cnt = s[2];
    if (a >= 0) {
      const double u = st[a];
      const double* l = st + lb;
      for (int t = 0; t < cnt; ++t) st[e[t]] -= l[t] * u;
      e += cnt;
    } else {
      const double d = st[-1 - a];
      if (d == 0.0) return false;  // KLU halts at a zero pivot of a block (halt_if_singular)
      const double inv_d = 1.0 / d;
      for (int t = lb; t < lb + cnt; ++t) st[t] = st[t] * inv_d;
    }
  }
  invert_pivots();
  return true;
}

void KluReplay::invert_row_scales() {
  inv_rs_.resize(n_);
  const double* __restrict rs = rs_.data();
  double* __restrict inv = inv_rs_.data();
  for (long i = 0; i < n_; ++i) inv[i] = 1.0 / rs[i];
}

void KluReplay::invert_pivots() {
  const double* __restrict u = p_.store.data() + p_.diag;
  inv_diag_.resize(n_);
  double* __restrict inv = inv_diag_.data();
  for (long k = 0; k < n_; ++k) inv[k] = 1.0 / u[k];
}

double KluReplay::rcond() const {
  const double* u = p_.store.data() + p_.diag;
  const long n = n_;
  double umin = std::fabs(u[0]), umax = umin;
  bool bad = !(umin > 0.0);  // zero or NaN
  for (long j = 1; j < n; ++j) {
    const double a = std::fabs(u[j]);
    bad |= !(a > 0.0);
    umin = umin < a ? umin : a;
    umax = umax > a ? umax : a;
  }
  if (bad) return 0.0;
  const double r = umin / umax;
  return std::isnan(r) || r == 0.0 ? 0.0 : r;
}

void KluReplay::tsolve(const double* b, double* x) {
  double* __restrict X = x_.data();
  const double* __restrict st = p_.store.data();
  const double* __restrict inv_diag = inv_diag_.data();
  const int* __restrict fp = p_.fwd_ptr.data();
  const int* __restrict fx = p_.fwd_x.data();
  const int* __restrict lp = p_.l_ptr.data();
  const int* __restrict lx = p_.l_x.data();
  const int* __restrict q = p_.q.data();
  for (size_t r = 0; r < p_.runs.size(); r += 2) {
    const int a = p_.runs[r], z = p_.runs[r + 1];
    if (a < z) {
      // U^T: row k's off-diagonal blocks' and U's entries, then U_kk (X = Q^T b on the way).
      for (int k = a; k < z; ++k) {
        double v = b[q[k]];
        for (int e = fp[k], end = fp[k + 1]; e < end; ++e) v -= st[e] * X[fx[e]];
        X[k] = v * inv_diag[k];
      }
    } else {
      // L^T (unit diagonal) of one block, backwards.
      for (int k = a - 1; k >= z; --k) {
        double v = X[k];
        for (int t = lp[k], end = lp[k + 1]; t < end; ++t) v -= st[t] * X[lx[t]];
        X[k] = v;
      }
    }
  }
  const long n = n_;
  const int* __restrict pn = p_.pnum.data();
  const double* __restrict inv_rs = inv_rs_.data();
  for (long k = 0; k < n; ++k) x[pn[k]] = X[k] * inv_rs[pn[k]];
}

void KluReplay::solve(const double* b, double* x) {
  double* __restrict X = x_.data();
  const double* __restrict st = p_.store.data();
  const double* __restrict inv_diag = inv_diag_.data();
  const int* __restrict fx = p_.fwd_x.data();
  const int* __restrict fp = p_.fwd_ptr.data();
  const int* __restrict oc = p_.off_cnt.data();
  const int* __restrict lp = p_.l_ptr.data();
  const int* __restrict lx = p_.l_x.data();
  const int* __restrict pn = p_.pnum.data();
  const double* __restrict inv_rs = inv_rs_.data();
  const int n = static_cast<int>(n_);
  for (int k = 0; k < n; ++k) X[k] = b[pn[k]] * inv_rs[pn[k]];  // X = P (R \ b)
  for (int bl = static_cast<int>(p_.blocks.size()) - 2; bl >= 0; --bl) {
    const int k1 = p_.blocks[bl], k2 = p_.blocks[bl + 1];
    if (k2 - k1 == 1) {
      X[k1] = X[k1] * inv_diag[k1];
    } else {
      for (int k = k1; k < k2; ++k) {  // L, unit diagonal, by columns
        const double v = X[k];
        for (int t = lp[k], end = lp[k + 1]; t < end; ++t) X[lx[t]] -= st[t] * v;
      }
      for (int k = k2 - 1; k >= k1; --k) {  // U, by columns, backwards
        const double v = X[k] * inv_diag[k];
        X[k] = v;
        for (int e = fp[k] + oc[k], end = fp[k + 1]; e < end; ++e) X[fx[e]] -= st[e] * v;
      }
    }
    if (bl > 0)  // the off-diagonal blocks above
      for (int k = k1; k < k2; ++k) {
        const double v = X[k];
        for (int e = fp[k], end = fp[k] + oc[k]; e < end; ++e) X[fx[e]] -= st[e] * v;
      }
  }
  const int* __restrict q = p_.q.data();
  for (int k = 0; k < n; ++k) x[q[k]] = X[k];
}

double KluReplay::rgrowth(const double* values) const {
  const double* st = p_.store.data();
  const double* diag = st + p_.diag;
  double growth = 1.0, block_min = 1.0;
  for (size_t j = 0; j < p_.grow_col.size(); ++j) {
    const int k = p_.grow_col[j];
    double max_a = 0.0, max_u = 0.0;
    for (int t = p_.grow_ptr[j]; t < p_.grow_ptr[j + 1]; ++t) {
      const int p = p_.grow_p[t];
      const double a = std::fabs(values[p] / rs_[p_.row[p]]);
      if (a > max_a) max_a = a;
    }
    for (int e = p_.fwd_ptr[k] + p_.off_cnt[k]; e < p_.fwd_ptr[k + 1]; ++e) {
      const double u = std::fabs(st[e]);
      if (u > max_u) max_u = u;
    }
    const double d = std::fabs(diag[k]);
    if (d > max_u) max_u = d;
    if (max_u != 0.0) {
      const double g = max_a / max_u;
      if (g < block_min) block_min = g;
    }
    if (p_.grow_end[j]) {
      if (block_min < growth) growth = block_min;
      block_min = 1.0;
    }
  }
  return growth;
}

}  // namespace lpesim::solvers
