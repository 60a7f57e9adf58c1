#include "solvers/integrators/embedded_rk.hpp"

#include <algorithm>
#include <cmath>

namespace lpesim::solvers {

namespace {

ButcherTableau make_bs32() {
  ButcherTableau t;
  t.name = "bs32";
  t.stages = 4;
  t.order = 3;
  t.embedded_order = 2;
  t.fsal = true;
  t.real_stability = 2.51;  // |R(z)| = 1 on the real axis for R = 1 + z + z^2/2 + z^3/6
  t.c = {0.0, 0.5, 0.75, 1.0};
  t.a = {0, 0, 0, 0,  //
         0.5, 0, 0, 0,  //
         0, 0.75, 0, 0,  //
         2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0};
  t.b = {2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0};
  // b - b_hat with b_hat = (7/24, 1/4, 1/3, 1/8), the 2nd-order solution.
  t.e = {2.0 / 9.0 - 7.0 / 24.0, 1.0 / 3.0 - 0.25, 4.0 / 9.0 - 1.0 / 3.0, -0.125};
  return t;
}

ButcherTableau make_dp54() {
  ButcherTableau t;
  t.name = "dp54";
  t.stages = 7;
  t.order = 5;
  t.embedded_order = 4;
  t.fsal = true;
  t.real_stability = 3.31;  // Hairer & Wanner's figure for DOPRI5
  t.c = {0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0};
  t.a = {0, 0, 0, 0, 0, 0, 0,  //
         0.2, 0, 0, 0, 0, 0, 0,  //
         3.0 / 40.0, 9.0 / 40.0, 0, 0, 0, 0, 0,  //
         44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0, 0, 0, 0,  //
         19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0, 0, 0,  //
         9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0, 0,  //
         35.0 / 384.0, 0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0};
  t.b = {35.0 / 384.0, 0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0};
  // b - b_hat with b_hat = (5179/57600, 0, 7571/16695, 393/640, -92097/339200, 187/2100, 1/40).
  t.e = {71.0 / 57600.0, 0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0};
  return t;
}

ButcherTableau make_ros23() {
  ButcherTableau t;
  t.name = "ros23";
  t.stages = 3;
  t.order = 2;
  t.embedded_order = 2;  // err = h/6 (k1 - 2 k2 + k3) is O(h^3): the controller's exponent 1/3
  t.fsal = true;
  t.linearly_implicit = true;
  t.real_stability = HUGE_VAL;  // L-stable
  t.c = {0.0, 0.5, 1.0};
  return t;
}

}  // namespace

const ButcherTableau& rosenbrock_23() {
  static const ButcherTableau t = make_ros23();
  return t;
}

const ButcherTableau& bogacki_shampine_32() {
  static const ButcherTableau t = make_bs32();
  return t;
}

const ButcherTableau& dormand_prince_54() {
  static const ButcherTableau t = make_dp54();
  return t;
}

const ButcherTableau* find_tableau(const std::string& name) {
  if (name == "bs32") return &bogacki_shampine_32();
  if (name == "dp54") return &dormand_prince_54();
  if (name == "ros23") return &rosenbrock_23();
  return nullptr;
}

int rk_step(const ButcherTableau& tab, const StageRhs& f, int n, double t, double h, const double* y,
            std::vector<std::vector<double>>& k, double* y_new, double* err, std::vector<double>& work) {
  const int s = tab.stages;
  k.resize(s);
  for (auto& ki : k) ki.resize(n);
  work.resize(n);
  for (int i = 1; i < s; ++i) {
    for (int q = 0; q < n; ++q) {
      double acc = 0;
      for (int j = 0; j < i; ++j) acc += tab.A(i, j) * k[j][q];
      work[q] = y[q] + h * acc;
    }
    if (!f(i, t + tab.c[i] * h, work.data(), k[i].data())) return i;
  }
  for (int q = 0; q < n; ++q) {
    double acc = 0, e = 0;
    for (int j = 0; j < s; ++j) {
      acc += tab.b[j] * k[j][q];
      e += tab.e[j] * k[j][q];
    }
    // FSAL: the last stage was evaluated at exactly this point (its row of a is b).
    y_new[q] = tab.fsal ? work[q] : y[q] + h * acc;
    err[q] = h * e;
  }
  return -1;
}

double error_norm(int n, const double* err, const double* y0, const double* y1, const double* atol, double rtol) {
  if (n == 0) return 0;
  double sum = 0;
  for (int i = 0; i < n; ++i) {
    const double w = atol[i] + rtol * std::max(std::fabs(y0[i]), std::fabs(y1[i]));
    const double r = err[i] / w;
    sum += r * r;
  }
  const double norm = std::sqrt(sum / n);
  return std::isfinite(norm) ? norm : HUGE_VAL;  // a NaN stage rejects the step, never accepts it
}

double stiffness_estimate(int n, const double* f0, const double* f1, const double* y0, const double* y1,
                          const double* atol, double rtol) {
  double num = 0, den = 0;
  for (int i = 0; i < n; ++i) {
    const double w = atol[i] + rtol * std::max(std::fabs(y0[i]), std::fabs(y1[i]));
    num += ((f1[i] - f0[i]) / w) * ((f1[i] - f0[i]) / w);
    den += ((y1[i] - y0[i]) / w) * ((y1[i] - y0[i]) / w);
  }
  if (!(den > 0) || !std::isfinite(num)) return 0;
  return std::sqrt(num / den);
}

double StepController::factor(double norm, int embedded_order, bool after_reject) const {
  const double hi = after_reject ? std::min(1.0, fac_max) : fac_max;
  if (!std::isfinite(norm)) return fac_min;  // NaN or infinite: shrink as far as allowed
  if (!(norm > 0)) return hi;                // an exact step (or an empty state vector)
  const double f = safety * std::pow(norm, -1.0 / (embedded_order + 1));
  return std::clamp(f, fac_min, hi);
}

void hermite(int n, double theta, double h, const double* y0, const double* f0, const double* y1, const double* f1,
             double* out) {
  const double t2 = theta * theta, t3 = t2 * theta;
  const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + theta, h01 = -2 * t3 + 3 * t2, h11 = t3 - t2;
  for (int i = 0; i < n; ++i) out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i];
}

double illinois_root(const std::function<double(double)>& g, double g0, double g1, double tol, int max_iter,
                     int* iterations) {
  double a = 0, b = 1, ga = g0, gb = g1;
  int side = 0, it = 0;  // which end was kept last time (-1: a, +1: b): Illinois halves a stale end
  while (b - a > tol && it < max_iter) {
    double x = b - gb * (b - a) / (gb - ga);
    // A secant point that does not shrink the bracket usefully (or is not finite): bisect.
    if (!(x > a && x < b)) x = 0.5 * (a + b);
    const double gx = g(x);
    ++it;
    if (gx == 0) {  // on the root: the change is due here
      b = x;
      break;
    }
    if (!std::isfinite(gx)) break;  // cannot tell the side: b, where g <= 0, is still a valid answer
    if (gx <= 0) {
      b = x;
      gb = gx;
      if (side == +1) ga *= 0.5;
      side = +1;
    } else {
      a = x;
      ga = gx;
      if (side == -1) gb *= 0.5;
      side = -1;
    }
  }
  if (iterations) *iterations = it;
  return b;
}

}  // namespace lpesim::solvers
