// KluReplay against KLU itself: on random sparse matrices with a block triangular form (single
// and larger diagonal blocks, off-diagonal blocks, rows and columns shuffled), its
// refactorisation, reciprocal condition estimate, pivot growth and solves must equal
// klu_l_refactor's, klu_l_rcond's, klu_l_rgrowth's, klu_l_tsolve's and klu_l_solve's up to the
// roundings of its reciprocals (it multiplies where KLU divides: a relative 1e-12 here, where
// any slip in the programs is of order one), and it must fail where klu_l_refactor fails.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <numeric>
#include <random>
#include <vector>

#include "solvers/backends/klu_replay.hpp"

using lpesim::solvers::KluReplay;

namespace {

struct Csc {
  long n = 0;
  std::vector<long> ptr, idx;
  std::vector<double> val;
};

// A block upper triangular matrix (blocks of 1 to 7, dense-ish inside, some entries above),
// its rows and columns permuted at random.
Csc random_btf(long n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), coin(0.0, 1.0);
  std::uniform_int_distribution<long> size(1, 7);
  std::vector<long> start{0};
  while (start.back() < n) start.push_back(std::min(n, start.back() + size(rng)));
  std::vector<long> blk(n);
  for (size_t b = 0; b + 1 < start.size(); ++b)
    for (long k = start[b]; k < start[b + 1]; ++k) blk[k] = static_cast<long>(b);
  std::vector<long> prow(n), pcol(n);
  std::iota(prow.begin(), prow.end(), 0);
  std::iota(pcol.begin(), pcol.end(), 0);
  std::shuffle(prow.begin(), prow.end(), rng);
  std::shuffle(pcol.begin(), pcol.end(), rng);
  std::vector<std::vector<std::pair<long, double>>> cols(n);
  for (long j = 0; j < n; ++j)
    for (long i = 0; i < n; ++i) {
      const bool in_block = blk[i] == blk[j];
      const bool keep = i == j || (in_block && coin(rng) < 0.6) || (blk[i] < blk[j] && coin(rng) < 0.05);
      if (keep) cols[pcol[j]].push_back({prow[i], (i == j ? 3.0 : 0.0) + u(rng)});
    }
  Csc m;
  m.n = n;
  m.ptr.push_back(0);
  for (auto& c : cols) {
    std::sort(c.begin(), c.end());
    for (auto& [i, v] : c) m.idx.push_back(i), m.val.push_back(v);
    m.ptr.push_back(static_cast<long>(m.idx.size()));
  }
  return m;
}

struct Klu {
  klu_l_common c{};
  klu_l_symbolic* s = nullptr;
  klu_l_numeric* num = nullptr;
  Klu() {
    klu_l_defaults(&c);
    c.ordering = 0;  // AMD, as the IDA back end chooses
  }
  ~Klu() {
    if (num) klu_l_free_numeric(&num, &c);
    if (s) klu_l_free_symbolic(&s, &c);
  }
};

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// The largest difference over the largest magnitude of KLU's result a (0 for two zero vectors).
double relative_difference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return 1.0;
  double diff = 0.0, size = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    diff = std::max(diff, std::fabs(a[i] - b[i]));
    size = std::max(size, std::fabs(a[i]));
  }
  return diff == 0.0 ? 0.0 : diff / size;
}
constexpr double kRoundings = 1e-12;
double largest_seen = 0.0;  // the largest relative difference met, reported by the first test
bool close(const std::vector<double>& a, const std::vector<double>& b) {
  const double d = relative_difference(a, b);
  largest_seen = std::max(largest_seen, d);
  return d <= kRoundings;
}
bool close(double a, double b) { return close(std::vector<double>{a}, std::vector<double>{b}); }

// x with M^T x = b (transposed) or M x = b: by KLU, and by the replay.
std::vector<double> klu_solution(Klu& k, const Csc& m, std::vector<double> b, bool transposed) {
  EXPECT_TRUE(transposed ? klu_l_tsolve(k.s, k.num, m.n, 1, b.data(), &k.c)
                         : klu_l_solve(k.s, k.num, m.n, 1, b.data(), &k.c));
  return b;
}
std::vector<double> replay_solution(KluReplay& r, const std::vector<double>& b, bool transposed) {
  std::vector<double> x(b.size());
  transposed ? r.tsolve(b.data(), x.data()) : r.solve(b.data(), x.data());
  return x;
}
std::vector<double> klu_tsolve(Klu& k, const Csc& m, const std::vector<double>& b) { return klu_solution(k, m, b, true); }
std::vector<double> replay_tsolve(KluReplay& r, const std::vector<double>& b) { return replay_solution(r, b, true); }
std::vector<double> klu_solve(Klu& k, const Csc& m, const std::vector<double>& b) { return klu_solution(k, m, b, false); }
std::vector<double> replay_solve(KluReplay& r, const std::vector<double>& b) { return replay_solution(r, b, false); }

// klu_l_rgrowth against the replay's.
void expect_same_growth(Klu& k, Csc& m, const std::vector<double>& v, KluReplay& r) {
  ASSERT_TRUE(klu_l_rgrowth(m.ptr.data(), m.idx.data(), const_cast<double*>(v.data()), k.s, k.num, &k.c));
  const double g = r.rgrowth(v.data());
  EXPECT_TRUE(close(k.c.rgrowth, g)) << k.c.rgrowth << " against " << g;
}

TEST(KluReplay, EqualsKluUpToItsReciprocals) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  long multi_block = 0, eliminations = 0;
  for (long n : {1L, 2L, 9L, 40L, 120L}) {
    for (int trial = 0; trial < 4; ++trial) {
      Csc m = random_btf(n, rng);
      Klu k;
      k.s = klu_l_analyze(n, m.ptr.data(), m.idx.data(), &k.c);
      ASSERT_NE(k.s, nullptr);
      multi_block += k.s->nblocks > 1 && k.s->nblocks < n;
      k.num = klu_l_factor(m.ptr.data(), m.idx.data(), m.val.data(), k.s, &k.c);
      ASSERT_NE(k.num, nullptr);
      KluReplay r;
      std::string why;
      ASSERT_TRUE(r.build(k.s, k.num, &k.c, n, m.ptr.data(), m.idx.data(), why)) << why;
      eliminations += r.eliminations();
      std::vector<double> b(n);
      for (auto& v : b) v = u(rng);
      EXPECT_TRUE(close(klu_tsolve(k, m, b), replay_tsolve(r, b))) << "after the factorisation, n " << n;
      EXPECT_TRUE(close(klu_solve(k, m, b), replay_solve(r, b))) << "after the factorisation, n " << n;
      expect_same_growth(k, m, m.val, r);
      for (int round = 0; round < 5; ++round) {
        std::vector<double> v = m.val;
        for (auto& x : v) x *= 1.0 + 0.5 * u(rng);
        ASSERT_TRUE(klu_l_refactor(m.ptr.data(), m.idx.data(), v.data(), k.s, k.num, &k.c));
        ASSERT_TRUE(r.refactor(v.data()));
        ASSERT_TRUE(klu_l_rcond(k.s, k.num, &k.c));
        const double rc = r.rcond();
        EXPECT_TRUE(close(k.c.rcond, rc)) << k.c.rcond << " against " << rc;
        for (auto& x : b) x = u(rng) * 1e3;
        EXPECT_TRUE(close(klu_tsolve(k, m, b), replay_tsolve(r, b))) << "n " << n << ", round " << round;
        EXPECT_TRUE(close(klu_solve(k, m, b), replay_solve(r, b))) << "n " << n << ", round " << round;
        expect_same_growth(k, m, v, r);
        std::vector<double> same = b;  // b and x the same array
        r.tsolve(same.data(), same.data());
        EXPECT_TRUE(same_bits(same, replay_tsolve(r, b)));
        same = b;
        r.solve(same.data(), same.data());
        EXPECT_TRUE(same_bits(same, replay_solve(r, b)));
      }
    }
  }
  EXPECT_GT(multi_block, 5);    // the matrices did have block structure
  EXPECT_GT(eliminations, 100);  // and blocks larger than one to eliminate
  // The reciprocals do round: the replay is not KLU bit for bit, and differs from it by little.
  EXPECT_GT(largest_seen, 0.0);
  RecordProperty("largest_relative_difference", std::to_string(largest_seen));
  std::printf("largest relative difference from KLU: %.3g\n", largest_seen);
}

// A column of zeros: in a block larger than one, klu_l_refactor halts on the zero pivot and so
// must the replay; in a single block both succeed, with rcond 0.
TEST(KluReplay, FailsWhereKluFails) {
  std::mt19937 rng(5);
  Csc m = random_btf(60, rng);
  Klu k;
  k.s = klu_l_analyze(m.n, m.ptr.data(), m.idx.data(), &k.c);
  k.num = klu_l_factor(m.ptr.data(), m.idx.data(), m.val.data(), k.s, &k.c);
  ASSERT_NE(k.num, nullptr);
  KluReplay r;
  std::string why;
  ASSERT_TRUE(r.build(k.s, k.num, &k.c, m.n, m.ptr.data(), m.idx.data(), why)) << why;
  int failures = 0, zero_rcond = 0;
  for (long col = 0; col < m.n; ++col) {
    std::vector<double> v = m.val;
    for (long p = m.ptr[col]; p < m.ptr[col + 1]; ++p) v[p] = 0.0;
    const bool klu_ok = klu_l_refactor(m.ptr.data(), m.idx.data(), v.data(), k.s, k.num, &k.c);
    ASSERT_EQ(klu_ok, r.refactor(v.data())) << "column " << col;
    if (klu_ok) {
      klu_l_rcond(k.s, k.num, &k.c);
      EXPECT_TRUE(close(k.c.rcond, r.rcond())) << k.c.rcond << " against " << r.rcond();
      EXPECT_EQ(k.c.rcond == 0.0, r.rcond() == 0.0);
      zero_rcond += r.rcond() == 0.0;
    }
    failures += !klu_ok;
  }
  EXPECT_GT(failures, 0);
  EXPECT_GT(zero_rcond, 0);
  // Back on the good values, both agree again.
  ASSERT_TRUE(klu_l_refactor(m.ptr.data(), m.idx.data(), m.val.data(), k.s, k.num, &k.c));
  ASSERT_TRUE(r.refactor(m.val.data()));
  std::vector<double> b(m.n, 1.0);
  EXPECT_TRUE(close(klu_tsolve(k, m, b), replay_tsolve(r, b)));
}

// A fresh factorisation of other values on the same pivot order reuses the programs and takes
// the new factors; one with another pivot order reads them; one with an earlier order finds its
// programs kept.
TEST(KluReplay, ReusesItsProgramsForTheSameStructure) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Csc m = random_btf(50, rng);
  Klu k;
  k.s = klu_l_analyze(m.n, m.ptr.data(), m.idx.data(), &k.c);
  KluReplay r;
  std::string why;
  std::vector<double> b(m.n);
  for (auto& x : b) x = u(rng);
  for (int round = 0; round < 3; ++round) {
    std::vector<double> v = m.val;
    for (auto& x : v) x *= 1.0 + 1e-3 * u(rng);  // small changes: the same pivots
    if (k.num) klu_l_free_numeric(&k.num, &k.c);
    k.num = klu_l_factor(m.ptr.data(), m.idx.data(), v.data(), k.s, &k.c);
    ASSERT_TRUE(r.build(k.s, k.num, &k.c, m.n, m.ptr.data(), m.idx.data(), why)) << why;
    EXPECT_TRUE(close(klu_tsolve(k, m, b), replay_tsolve(r, b))) << "round " << round;
  }
  EXPECT_EQ(r.programs_read(), 1);
  // Every entry but a column's last a millionth of before: other pivots.
  std::vector<double> v = m.val;
  for (long col = 0; col < m.n; ++col)
    for (long p = m.ptr[col]; p + 1 < m.ptr[col + 1]; ++p) v[p] *= 1e-6;
  klu_l_free_numeric(&k.num, &k.c);
  k.num = klu_l_factor(m.ptr.data(), m.idx.data(), v.data(), k.s, &k.c);
  ASSERT_NE(k.num, nullptr);
  ASSERT_TRUE(r.build(k.s, k.num, &k.c, m.n, m.ptr.data(), m.idx.data(), why)) << why;
  EXPECT_EQ(r.programs_read(), 2);
  EXPECT_TRUE(close(klu_tsolve(k, m, b), replay_tsolve(r, b)));
  for (auto& x : v) x *= 1.0 + 0.1 * u(rng);
  ASSERT_TRUE(klu_l_refactor(m.ptr.data(), m.idx.data(), v.data(), k.s, k.num, &k.c));
  ASSERT_TRUE(r.refactor(v.data()));
  EXPECT_TRUE(close(klu_tsolve(k, m, b), replay_tsolve(r, b)));
  // Back to the first pivot order: its programs come back from the ones kept, also after an
  // invalidate (what the IDA adapter does before each klu_factor).
  r.invalidate();
  EXPECT_FALSE(r.built());
  klu_l_free_numeric(&k.num, &k.c);
  k.num = klu_l_factor(m.ptr.data(), m.idx.data(), m.val.data(), k.s, &k.c);
  ASSERT_TRUE(r.build(k.s, k.num, &k.c, m.n, m.ptr.data(), m.idx.data(), why)) << why;
  EXPECT_EQ(r.programs_read(), 2);
  EXPECT_TRUE(close(klu_tsolve(k, m, b), replay_tsolve(r, b)));
  v = m.val;
  for (auto& x : v) x *= 1.0 + 0.1 * u(rng);
  ASSERT_TRUE(klu_l_refactor(m.ptr.data(), m.idx.data(), v.data(), k.s, k.num, &k.c));
  ASSERT_TRUE(r.refactor(v.data()));
  EXPECT_TRUE(close(klu_tsolve(k, m, b), replay_tsolve(r, b)));
  // clear() keeps nothing.
  r.clear();
  ASSERT_TRUE(r.build(k.s, k.num, &k.c, m.n, m.ptr.data(), m.idx.data(), why)) << why;
  EXPECT_EQ(r.programs_read(), 3);
}

TEST(KluReplay, RefusesWhatItDoesNotReplay) {
  std::mt19937 rng(3);
  Csc m = random_btf(10, rng);
  Klu k;
  k.c.scale = 1;  // sum scaling: not replayed
  k.s = klu_l_analyze(m.n, m.ptr.data(), m.idx.data(), &k.c);
  k.num = klu_l_factor(m.ptr.data(), m.idx.data(), m.val.data(), k.s, &k.c);
  KluReplay r;
  std::string why;
  EXPECT_FALSE(r.build(k.s, k.num, &k.c, m.n, m.ptr.data(), m.idx.data(), why));
  EXPECT_NE(why.find("scale"), std::string::npos) << why;
  EXPECT_FALSE(r.built());
  EXPECT_FALSE(r.build(nullptr, nullptr, &k.c, m.n, m.ptr.data(), m.idx.data(), why));
}

}  // namespace
