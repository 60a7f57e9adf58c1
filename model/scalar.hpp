#pragma once
// Scalar helpers shared by every templated residual: the same code runs on double (values)
// and on ceres::Jet (exact Jacobians). Branches decide on the value part only, so the
// derivative is that of the branch taken.
#include <cmath>
#include <type_traits>

namespace lpesim::model {

inline double value_of(double x) { return x; }
template <class T>
auto value_of(const T& x) -> decltype(x.a) { return x.a; }

template <class T>
T abs_of(const T& x) { return value_of(x) < 0.0 ? T(-x) : x; }

template <class T>
T max_of(const T& a, double b) { return value_of(a) >= b ? a : T(b); }
template <class T>
T min_of(const T& a, double b) { return value_of(a) <= b ? a : T(b); }

// C1 smooth max and min: exactly max(a, b) when |a - b| >= w, a quadratic blend inside. The
// model's clamps use these so that Newton-type solvers see no jump in a derivative, while
// values away from the clamp (the design point among them) are exact.
template <class T>
T smooth_max(const T& a, double b, double w) {
  const double d = value_of(a) - b;
  if (d >= w) return a;
  if (d <= -w) return T(b);
  T e = a - b + w;
  return b + e * e / (4.0 * w);
}
template <class T>
T smooth_min(const T& a, double b, double w) {
  const double d = b - value_of(a);
  if (d >= w) return a;
  if (d <= -w) return T(b);
  T e = b - a + w;
  return b - e * e / (4.0 * w);
}

}  // namespace lpesim::model
