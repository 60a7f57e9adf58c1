#pragma once
// A scalar that carries, beside its value, what the value depends on: an abstract
// interpretation of the templated residual that proves which rows have partials that cannot
// change within a mode (EngineModel::constant_partials). Seeded quantities (the unknowns, or
// the states) enter as Affine, the others that change from step to step as Parameter; literals
// and spec constants are Constant. A row whose residual comes out Affine or lower is affine in
// the seeded quantities with coefficients built from constants only, so its partials are the
// same at every point of the mode, bit for bit: a Jet computes them from those constants alone,
// in an order that does not depend on the point.
//
// Soundness rests on two rules: every operation is overloaded here (no conversion to double
// exists, so an operation missed is a compile error, not a silent Constant), and every branch
// on a value that is not Constant (value_of, a comparison) taints the row, since the form the
// branch picks may change from point to point.
#include <algorithm>
#include <cstdint>

namespace lpesim::model {

// The lattice, lowest first: the result of combining two values is at least the higher.
enum class Dep : uint8_t { Constant, Parameter, Affine, Other };

struct Tracked {
  double a = 0.0;
  Dep d = Dep::Constant;
  Tracked() = default;
  explicit Tracked(double v, Dep dep = Dep::Constant) : a(v), d(dep) {}
};

// Set by a branch on a value that is not Constant; EngineModel::constant_partials clears it
// before a row and reads it after.
inline thread_local bool tracked_branch = false;

inline double value_of(const Tracked& x) {
  if (x.d != Dep::Constant) tracked_branch = true;
  return x.a;
}

namespace tracked {
inline Dep sum(Dep p, Dep q) { return std::max(p, q); }
// A product stays affine only with a Constant factor; Parameter times Affine has a coefficient
// that moves with the parameter.
inline Dep product(Dep p, Dep q) {
  if (p == Dep::Constant) return q;
  if (q == Dep::Constant) return p;
  return p == Dep::Parameter && q == Dep::Parameter ? Dep::Parameter : Dep::Other;
}
inline Dep quotient(Dep p, Dep q) {
  if (q == Dep::Constant) return p;
  return p <= Dep::Parameter && q == Dep::Parameter ? Dep::Parameter : Dep::Other;
}
// Any nonlinear function: Constant and Parameter stay what they are, Affine becomes Other.
inline Dep nonlinear(Dep p) { return p <= Dep::Parameter ? p : Dep::Other; }
inline void branch(Dep p) { if (p != Dep::Constant) tracked_branch = true; }
}  // namespace tracked

inline Tracked operator+(const Tracked& x) { return x; }
inline Tracked operator-(const Tracked& x) { return Tracked(-x.a, x.d); }
inline Tracked operator+(const Tracked& x, const Tracked& y) { return Tracked(x.a + y.a, tracked::sum(x.d, y.d)); }
inline Tracked operator-(const Tracked& x, const Tracked& y) { return Tracked(x.a - y.a, tracked::sum(x.d, y.d)); }
inline Tracked operator*(const Tracked& x, const Tracked& y) { return Tracked(x.a * y.a, tracked::product(x.d, y.d)); }
inline Tracked operator/(const Tracked& x, const Tracked& y) { return Tracked(x.a / y.a, tracked::quotient(x.d, y.d)); }
inline Tracked operator+(const Tracked& x, double s) { return Tracked(x.a + s, x.d); }
inline Tracked operator+(double s, const Tracked& x) { return Tracked(s + x.a, x.d); }
inline Tracked operator-(const Tracked& x, double s) { return Tracked(x.a - s, x.d); }
inline Tracked operator-(double s, const Tracked& x) { return Tracked(s - x.a, x.d); }
inline Tracked operator*(const Tracked& x, double s) { return Tracked(x.a * s, x.d); }
inline Tracked operator*(double s, const Tracked& x) { return Tracked(s * x.a, x.d); }
inline Tracked operator/(const Tracked& x, double s) { return Tracked(x.a / s, x.d); }
inline Tracked operator/(double s, const Tracked& x) { return Tracked(s / x.a, tracked::quotient(Dep::Constant, x.d)); }
inline Tracked& operator+=(Tracked& x, const Tracked& y) { return x = x + y; }
inline Tracked& operator-=(Tracked& x, const Tracked& y) { return x = x - y; }
inline Tracked& operator*=(Tracked& x, const Tracked& y) { return x = x * y; }
inline Tracked& operator/=(Tracked& x, const Tracked& y) { return x = x / y; }
inline Tracked& operator+=(Tracked& x, double s) { return x = x + s; }
inline Tracked& operator-=(Tracked& x, double s) { return x = x - s; }
inline Tracked& operator*=(Tracked& x, double s) { return x = x * s; }
inline Tracked& operator/=(Tracked& x, double s) { return x = x / s; }

#define LPESIM_TRACKED_COMPARE(OP)                                                                  \
  inline bool operator OP(const Tracked& x, const Tracked& y) {                                    \
    tracked::branch(x.d); tracked::branch(y.d); return x.a OP y.a;                                 \
  }                                                                                                \
  inline bool operator OP(const Tracked& x, double s) { tracked::branch(x.d); return x.a OP s; }   \
  inline bool operator OP(double s, const Tracked& x) { tracked::branch(x.d); return s OP x.a; }
LPESIM_TRACKED_COMPARE(<)
LPESIM_TRACKED_COMPARE(<=)
LPESIM_TRACKED_COMPARE(>)
LPESIM_TRACKED_COMPARE(>=)
LPESIM_TRACKED_COMPARE(==)
LPESIM_TRACKED_COMPARE(!=)
#undef LPESIM_TRACKED_COMPARE

// The functions the residuals call (found by argument-dependent lookup, as ceres::Jet's are).
// Their values are not needed to decide a tag, only to steer the branches, so plain std
// functions serve.
Tracked sqrt(const Tracked& x);
Tracked pow(const Tracked& x, double e);
Tracked pow(const Tracked& x, const Tracked& e);
Tracked pow(double b, const Tracked& e);
Tracked abs(const Tracked& x);
Tracked log(const Tracked& x);
Tracked exp(const Tracked& x);

}  // namespace lpesim::model
