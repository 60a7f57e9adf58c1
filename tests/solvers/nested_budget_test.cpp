// The general nested back end on a dense block: its work grows as max_iterations^depth, so a
// solve must end when it has used its evaluation budget, as a located failure, not run on.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "solvers/algebraic_system.hpp"
#include "solvers/registry.hpp"

using namespace lpesim::solvers;

namespace {

// r_i = x_i + 0.1 x_i^3 - 0.1 sum_j x_j - 1 - 0.01 i: every equation has every unknown (one dense
// block), and each can be solved for any of them.
class Dense final : public AlgebraicSystem {
 public:
  explicit Dense(int n) : n_(n), scale_(n, 1.0), lo_(n, -1e300), hi_(n, 1e300) {
    p_.rows = p_.cols = n;
    p_.row_ptr.push_back(0);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) p_.col.push_back(j);
      p_.row_ptr.push_back(static_cast<int>(p_.col.size()));
    }
  }
  int size() const override { return n_; }
  void residual(const double* x, double* r) override {
    double s = 0;
    for (int j = 0; j < n_; ++j) s += x[j];
    for (int i = 0; i < n_; ++i) r[i] = x[i] + 0.1 * x[i] * x[i] * x[i] - 0.1 * s - 1.0 - 0.01 * i;
  }
  const SparsityPattern& sparsity() const override { return p_; }
  void jacobian(const double* x, double* v) override {
    int k = 0;
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j) v[k++] = (i == j ? 1.0 + 0.3 * x[i] * x[i] : 0.0) - 0.1;
  }
  const std::vector<double>& variable_scales() const override { return scale_; }
  const std::vector<double>& lower_bounds() const override { return lo_; }
  const std::vector<double>& upper_bounds() const override { return hi_; }
  std::string variable_name(int i) const override { return "x" + std::to_string(i); }
  std::string equation_name(int i) const override { return "r" + std::to_string(i); }
  double residual_one(int eq, const double* x) override {
    std::vector<double> r(n_);
    residual(x, r.data());
    return r[eq];
  }
  double derivative_one(int eq, int var, const double* x) override {
    return (eq == var ? 1.0 + 0.3 * x[var] * x[var] : 0.0) - 0.1;
  }

 private:
  int n_;
  SparsityPattern p_;
  std::vector<double> scale_, lo_, hi_;
};

TEST(NestedBudget, ADeepPlanEndsWhenItsEvaluationsAreUsedUp) {
  const BackendInfo* b = find_backend("nested");
  ASSERT_TRUE(b && b->make);
  OptionMap o;
  o.set("max_evaluations", "300");
  auto solver = b->make(o);
  Dense sys(8);
  std::vector<double> x(8, 0.0);
  const auto t0 = std::chrono::steady_clock::now();
  SolveReport r = solver->solve(sys, x.data());
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.termination, Termination::MaxEvaluations) << r.brief();
  EXPECT_LT(s, 5.0);
}

TEST(NestedBudget, ABadBudgetIsAnOptionError) {
  OptionMap o;
  o.set("max_evaluations", "0");
  EXPECT_THROW(find_backend("nested")->make(o), OptionError);
}

}  // namespace
