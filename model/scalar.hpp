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

}  // namespace lpesim::model
