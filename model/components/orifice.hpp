#pragma once
// Orifice-type elements: valves, injectors, lines, jacket (Eqs. 24-26), m = a sqrt(2 rho dp).
// Regularisation (the model's choice, the same for every back end): a laminar floor,
//   dp = m (|m| + m_t) / (2 rho a^2),
// quadratic (turbulent, assumption 17) for |m| >> m_t and linear through zero, so the
// relation is smooth (C1), odd (reverse flow is resisted the same way) and inverts exactly.
#include <cmath>

#include "model/scalar.hpp"

namespace lpesim::model::orifice {

// Flow term m (|m| + m_t); the residual is 2 rho a^2 dp - flow_term.
template <class T>
[[gnu::always_inline]] inline T flow_term(const T& m, double m_t) { return m * (abs_of(m) + m_t); }

// Eq. 26 as the model's residual (before its 1/scale): 2 rho a^2 dp - m (|m| + m_t), zero on
// the law; written in dp so that a closed valve (a = 0) leaves it finite.
template <class T>
[[gnu::always_inline]] inline T residual(const T& m, const T& dp, const T& a, double rho, double m_t) {
  return 2.0 * rho * a * a * dp - flow_term(m, m_t);
}
// With no liquid at its inlet nothing flows: m (m_s + m_t) = 0, scaled like the law.
template <class T>
[[gnu::always_inline]] inline T closed_residual(const T& m, double m_s, double m_t) { return m * (m_s + m_t); }

[[gnu::always_inline]] inline double dp_from_flow(double m, double a, double rho, double m_t) {
  return m * (std::abs(m) + m_t) / (2.0 * rho * a * a);
}

// The exact inverse of dp_from_flow: solves m (|m| + m_t) = 2 rho a^2 dp for m.
[[gnu::always_inline]] inline double flow_from_dp(double dp, double a, double rho, double m_t) {
  double c = 2.0 * rho * a * a * std::abs(dp);
  double m = 2.0 * c / (m_t + std::sqrt(m_t * m_t + 4.0 * c));  // cancellation-free root
  return dp >= 0 ? m : -m;
}

// Effective area that makes (m, dp) a point of the law: the sizing step's Cd*A.
inline double area_for(double m, double dp, double rho, double m_t) {
  return std::sqrt(m * (std::abs(m) + m_t) / (2.0 * rho * dp));
}

}  // namespace lpesim::model::orifice
