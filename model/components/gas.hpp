#pragma once
// Gas relations of the chambers, turbine and nozzle.
#include <bit>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "model/scalar.hpp"

namespace lpesim::model::gas {

// pow for the laws below, on values with a one-entry memory per law and thread (on Jets plain
// pow). A nested start-up evaluates these laws some 400 000 times, and a fifth of the calls
// repeat the previous call's arguments bit for bit: the final check evaluates the nozzle's
// area-Mach row at the iterate its Newton solve evaluated last, and a chamber's Gamma(k) is
// asked again while its k has not moved. The same arguments give the same result, so nothing
// changes but the work. Keys are bit patterns (pow tells +0 from -0); the initial entry is
// pow(1, 1) = 1.
template <int Law, class T>
[[gnu::always_inline]] inline T law_pow(const T& a, const T& b) {
  using std::pow;
  if constexpr (std::is_same_v<T, double>) {
    thread_local std::uint64_t key_a = 0x3ff0000000000000u, key_b = 0x3ff0000000000000u;
    thread_local double value = 1.0;
    const auto ba = std::bit_cast<std::uint64_t>(a), bb = std::bit_cast<std::uint64_t>(b);
    if (ba == key_a && bb == key_b) return value;
    key_a = ba;
    key_b = bb;
    return value = pow(a, b);
  } else {
    return pow(a, b);
  }
}

// Eq. 21: Gamma(k) = sqrt(k) (2/(k+1))^((k+1)/(2(k-1))).
template <class T>
T Gamma(const T& k) {
  using std::sqrt;
  return sqrt(k) * law_pow<0>(T(2.0 / (k + 1.0)), T((k + 1.0) / (2.0 * (k - 1.0))));
}

// Eq. 11: adiabatic work of the expansion p -> p_exit; no work without a pressure ratio
// (a smooth floor 1 kJ/kg wide, far below the design value of about 1 MJ/kg). The model passes
// the width times its smoothing_scale ([engine] smoothing_scale; 1: the defaults here).
template <class T>
T adiabatic_work(const T& k, const T& R, const T& Tgas, const T& p, double p_exit, double width = 1e3) {
  using std::pow;
  return smooth_max(T(k / (k - 1.0) * R * Tgas * (1.0 - pow(p_exit / p, (k - 1.0) / k))), 0.0, width);
}

// C2 = sqrt(2 W) (nomenclature), kept finite and differentiable at W = 0 (1 m/s floor; the
// floor's smooth_max is `width` J/kg wide).
// Its square, C2^2 = 2 W + 1 m^2/s^2 (the turbine stage's residual is C^2 minus this).
template <class T>
[[gnu::always_inline]] inline T spouting_velocity_squared(const T& W, double width = 1.0) {
  return 2.0 * smooth_max(W, 0.0, width) + 1.0;
}
template <class T>
[[gnu::always_inline]] inline T spouting_velocity(const T& W, double width = 1.0) {
  using std::sqrt;
  return sqrt(spouting_velocity_squared(W, width));
}

// Eq. 12 generalised: eta = c0 + c1 (u/C) + c2 (u/C)^2, not below zero (smooth floor).
template <class T>
T turbine_efficiency(const T& ratio, const double c[3], double width = 1e-3) {
  return smooth_max(T(c[0] + c[1] * ratio + c[2] * ratio * ratio), 0.0, width);
}

// Isentropic area ratio A/A* at Mach M.
template <class T>
T area_ratio(const T& M, const T& k) {
  return law_pow<1>(T(2.0 / (k + 1.0) * (1.0 + 0.5 * (k - 1.0) * M * M)), T((k + 1.0) / (2.0 * (k - 1.0)))) / M;
}

template <class T>
T exit_pressure_ratio(const T& M, const T& k) {
  return law_pow<2>(T(1.0 + 0.5 * (k - 1.0) * M * M), T(-k / (k - 1.0)));
}

// Thrust coefficient with the pressure term, Cf = Gamma sqrt(2k/(k-1) (1 - (pe/pc)^((k-1)/k)))
// + (pe/pc - pa/pc) eps, with the isentropic (pe/pc)^((k-1)/k) = 1 / (1 + (k-1)/2 M^2) at the
// exit Mach number M (no power function: this runs in every residual) and Gamma = Gamma(k).
template <class T>
T thrust_coefficient(const T& k, const T& Gam, const T& M, const T& pe_pc, double eps, const T& pa_pc) {
  using std::sqrt;
  T a = 0.5 * (k - 1.0) * M * M;
  return Gam * sqrt(2.0 * k / (k - 1.0) * (a / (1.0 + a))) + (pe_pc - pa_pc) * eps;
}
// Supersonic exit Mach number of a nozzle of area ratio eps (plain Newton, for sizing and guesses).
inline double supersonic_mach(double eps, double k) {
  double M = 2.0 + std::log(eps);
  for (int i = 0; i < 60; ++i) {
    double f = area_ratio(M, k) - eps, h = 1e-7 * M;
    double d = (area_ratio(M + h, k) - area_ratio(M - h, k)) / (2 * h);
    double step = f / d;
    M -= step;
    if (M < 1.0001) M = 1.0001;
    if (std::abs(step) < 1e-14 * M) break;
  }
  return M;
}

}  // namespace lpesim::model::gas
