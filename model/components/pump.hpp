#pragma once
// Centrifugal pump, Eqs. (1)-(8) and (13). H is the specific energy g*H_m (J/kg), which makes
// Eqs. (3), (6), (8) dimensionally consistent; then H(Q_p, w_p) = (0.97 + 0.325 - 0.296) H_p
// = 0.999 H_p.
#include "model/scalar.hpp"

namespace lpesim::model::pump {

struct Coefficients {
  double A, B, C;  // Eqs. 3, 6, 8: a = A w^2, b = B w, c = C
};

inline Coefficients coefficients(double H_p, double Q_p, double w_p, double q_p) {
  double h = H_p / (w_p * w_p), qw = Q_p / w_p;
  return {(0.97 + 0.8 * q_p) * h, (0.325 - 0.8 * q_p) * h / qw, 0.296 * h / (qw * qw)};
}

// Eq. 4 solved for the impeller exit geometry b2 tan(beta2) that gives q_p.
inline double b2_tan_beta2(double q_p, double H_p, double Q_p, double w_p, double Kz, double eta_zp) {
  const double pi = 3.14159265358979323846;
  return (1.0 / q_p - 1.0) * Q_p * w_p * Kz * eta_zp / (2.0 * pi * H_p);
}

// Eq. 1 (times g): H = a + b Q - c Q^2.
template <class T>
[[gnu::always_inline]] inline T head(const T& a, const T& b, double C, const T& Q) { return a + b * Q - C * Q * Q; }

// Eqs. 2 and 5: a = A w^2, b = B w.
template <class T>
[[gnu::always_inline]] inline T coef_a(double A, const T& w) { return A * w * w; }
template <class T>
[[gnu::always_inline]] inline T coef_b(double B, const T& w) { return B * w; }

// Volume flow Q = m / rho, and its inverse.
template <class T>
[[gnu::always_inline]] inline T volume_flow(const T& m, double rho) { return m / rho; }
[[gnu::always_inline]] inline double mass_flow(double Q, double rho) { return Q * rho; }

// The pressure rise of a head H (J/kg): dp = rho H, and its inverse.
template <class T>
[[gnu::always_inline]] inline T rise(double rho, const T& H) { return rho * H; }
[[gnu::always_inline]] inline double head_of_rise(double dp, double rho) { return dp / rho; }
// With no liquid at its inlet nothing flows through the pump: m (dp_s / m_s) = 0.
template <class T>
[[gnu::always_inline]] inline T closed_rise_residual(const T& m, double dp_s_over_m_s) { return m * dp_s_over_m_s; }

// Hydraulic power P_hyd = m H.
template <class T>
[[gnu::always_inline]] inline T hydraulic_power(const T& m, const T& H) { return m * H; }

// Shaft power: P_hyd / eta while the pump works the liquid; a pump driven by the liquid
// (negative head at low speed) returns only eta of it. The two branches are joined C1
// (smooth_max + smooth_min of the same argument add up to it exactly) over `width` W.
template <class T>
[[gnu::always_inline]] inline T shaft_power(const T& ph, const T& eta, double width) {
  return smooth_max(ph, 0.0, width) / eta + smooth_min(ph, 0.0, width) * eta;
}

// Efficiency, a parabola in the flow coefficient phi = Q/w peaking at the design point,
// floored at kEfficiencyFloor eta_d so that the torque of Eq. 13 stays finite at shut-off
// (smooth_max never returns less than its floor, so every root has eta >= the floor: the
// unknown's lower bound, pump_element.cpp).
inline constexpr double kEfficiencyFloor = 0.1;
template <class T>
T efficiency(const T& Q, const T& w_eff, double eta_d, double phi_d, double kappa) {
  T x = Q / (w_eff * phi_d) - 1.0;
  T eta = eta_d * (1.0 - kappa * x * x);
  return smooth_max(eta, kEfficiencyFloor * eta_d, 0.02 * eta_d);
}

}  // namespace lpesim::model::pump
