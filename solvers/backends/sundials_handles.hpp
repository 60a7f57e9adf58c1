#pragma once
// Owners of SUNDIALS objects (RAII): each frees its object when it is destroyed or given another,
// so no exit path of an adapter leaks one. A handle converts to the raw pointer SUNDIALS calls
// take. Members holding them are declared context first and solver memory last, so that they
// are freed in the reverse order, memory first (it refers to the linear solver, the matrix and
// the vectors, all made in the context).
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

namespace lpesim::solvers::sundials {

template <class T, void (*Free)(T)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(T h) : h_(h) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) reset(std::exchange(o.h_, nullptr));
    return *this;
  }
  ~Handle() { reset(); }
  // Takes ownership of h (nullptr: none), freeing what it held.
  Handle& operator=(T h) {
    reset(h);
    return *this;
  }
  void reset(T h = nullptr) {
    if (h_) Free(h_);
    h_ = h;
  }
  T get() const { return h_; }
  operator T() const { return h_; }

 private:
  T h_ = nullptr;
};

inline void free_context(SUNContext c) { SUNContext_Free(&c); }
inline void free_vector(N_Vector v) { N_VDestroy(v); }
inline void free_matrix(SUNMatrix m) { SUNMatDestroy(m); }
inline void free_linear_solver(SUNLinearSolver s) { SUNLinSolFree(s); }

using Context = Handle<SUNContext, free_context>;
using Vector = Handle<N_Vector, free_vector>;
using Matrix = Handle<SUNMatrix, free_matrix>;
using LinearSolver = Handle<SUNLinearSolver, free_linear_solver>;

// A new SUNContext, or none (a null handle) if SUNDIALS cannot make one.
inline Context make_context() {
  SUNContext c = nullptr;
  if (SUNContext_Create(nullptr, &c) != 0) return Context();
  return Context(c);
}

// Debian 12 ships SUNDIALS 6.4 built without optimisation (-O0: every loop of its serial vector
// keeps its index and sum on the stack), so on the engine's 203 unknowns IDA spent about 40 % of
// its instructions in N_VLinearSum, N_VWrmsNorm, N_VLinearCombination, ... The operations below
// are the serial vector's own, with the semantics of the SUNDIALS 6 documentation ("Description
// of the NVECTOR operations"), compiled here with the project's flags. They are installed into
// a serial vector's table of operations (a documented extension point: a vector type is its
// table); clones copy the table (N_VCloneEmpty_Serial -> N_VCopyOps), so every vector the
// integrator makes from the one it is given uses them. Aliasing (z the same as x or y) is
// allowed by SUNDIALS and harmless here: every element is read before it is written.
namespace serial_ops {

// The element-wise operations (no sum across elements, so the order of operations and every
// result are the same) in two versions, the CPU's choice at load time: AVX2, four doubles at a
// time, where the processor has it (not FMA: a * x + b * y stays two roundings), and the
// baseline x86-64's SSE2 elsewhere. IDA calls them several times in every step.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define LPESIM_ELEMENTWISE [[gnu::target_clones("avx2", "default")]]
#else
#define LPESIM_ELEMENTWISE
#endif

inline realtype* d(N_Vector v) { return NV_DATA_S(v); }
inline sunindextype len(N_Vector v) { return NV_LENGTH_S(v); }

LPESIM_ELEMENTWISE inline void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const realtype *xd = d(x), *yd = d(y);
  realtype* zd = d(z);
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
}
LPESIM_ELEMENTWISE inline void constant(realtype c, N_Vector z) { std::fill(d(z), d(z) + len(z), c); }
LPESIM_ELEMENTWISE inline void prod(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) d(z)[i] = d(x)[i] * d(y)[i];
}
LPESIM_ELEMENTWISE inline void div(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) d(z)[i] = d(x)[i] / d(y)[i];
}
LPESIM_ELEMENTWISE inline void scale(realtype c, N_Vector x, N_Vector z) {
  const realtype* xd = d(x);
  realtype* zd = d(z);
  const sunindextype n = len(x);
  if (c == 1.0) {
    if (xd != zd) std::memmove(zd, xd, static_cast<size_t>(n) * sizeof(realtype));
    return;
  }
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}
LPESIM_ELEMENTWISE inline void abs(N_Vector x, N_Vector z) {
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) d(z)[i] = std::abs(d(x)[i]);
}
LPESIM_ELEMENTWISE inline void inv(N_Vector x, N_Vector z) {
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) d(z)[i] = 1.0 / d(x)[i];
}
LPESIM_ELEMENTWISE inline void add_const(N_Vector x, realtype b, N_Vector z) {
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) d(z)[i] = d(x)[i] + b;
}
inline realtype dot(N_Vector x, N_Vector y) {
  realtype s = 0;
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) s += d(x)[i] * d(y)[i];
  return s;
}
inline realtype max_norm(N_Vector x) {
  realtype m = 0;
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) m = std::max(m, std::abs(d(x)[i]));
  return m;
}
// The weighted sums of squares behind IDA's norms (about five a step) in four interleaved
// partial sums, element i into sum i mod 4, added pairwise at the end. One running sum, as
// SUNDIALS' serial vector adds, is a chain of n dependent additions: on the engine's 203 unknowns
// that chain was 4 % of an IDA start-up's wall time. The order of a sum is the implementation's
// (SUNDIALS' parallel vectors add in other orders); the result differs from the running sum's
// in the last bits only.
template <class Term>
[[gnu::always_inline]] inline realtype sum4(sunindextype n, Term term) {
  realtype s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  sunindextype i = 0;
  for (; i + 4 <= n; i += 4) {
    s0 += term(i);
    s1 += term(i + 1);
    s2 += term(i + 2);
    s3 += term(i + 3);
  }
  if (i < n) s0 += term(i++);
  if (i < n) s1 += term(i++);
  if (i < n) s2 += term(i);
  return (s0 + s1) + (s2 + s3);
}
inline realtype wsqr_sum(N_Vector x, N_Vector w) {
  const realtype *xd = d(x), *wd = d(w);
  return sum4(len(x), [&](sunindextype i) {
    const realtype p = xd[i] * wd[i];
    return p * p;
  });
}
inline realtype wsqr_sum_mask(N_Vector x, N_Vector w, N_Vector id) {
  const realtype *xd = d(x), *wd = d(w), *md = d(id);
  return sum4(len(x), [&](sunindextype i) {
    const realtype p = xd[i] * wd[i];
    return md[i] > 0.0 ? p * p : 0.0;
  });
}
inline realtype wrms_norm(N_Vector x, N_Vector w) {
  return std::sqrt(wsqr_sum(x, w) / static_cast<realtype>(len(x)));
}
inline realtype wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id) {
  return std::sqrt(wsqr_sum_mask(x, w, id) / static_cast<realtype>(len(x)));
}
inline realtype wl2_norm(N_Vector x, N_Vector w) { return std::sqrt(wsqr_sum(x, w)); }
inline realtype min(N_Vector x) {
  const sunindextype n = len(x);
  realtype m = n > 0 ? d(x)[0] : 0.0;
  for (sunindextype i = 1; i < n; ++i) m = std::min(m, d(x)[i]);
  return m;
}
inline realtype l1_norm(N_Vector x) {
  realtype s = 0;
  const sunindextype n = len(x);
  for (sunindextype i = 0; i < n; ++i) s += std::abs(d(x)[i]);
  return s;
}
// z = sum_i c[i] X[i]; z may be any of X[0..5] (IDA's predictor and interpolation pass z = X[0]).
// One pass over the elements, four at a time (GCC's vector extension: one AVX2 operation in the
// AVX2 version, two SSE2 ones in the baseline's), every load of an element before its store,
// which is what makes aliasing harmless; not one pass per vector, which for IDA's 2 to 6
// vectors of the engine's DAE loaded and stored z each time
// (this was IDA's largest vector operation, 8 % of a start-up's instructions). The sum is
// taken in the order of those passes, c[0] X[0] + c[1] X[1] + ..., so the results are the same.
using Quad = double __attribute__((vector_size(32)));
template <int NV>
[[gnu::always_inline]] inline void combine(const realtype* c, const realtype* const* x, realtype* z, sunindextype n) {
  Quad cv[NV];
  for (int i = 0; i < NV; ++i) cv[i] = Quad{c[i], c[i], c[i], c[i]};
  sunindextype j = 0;
  for (; j + 4 <= n; j += 4) {
    Quad v, s;
    std::memcpy(&v, x[0] + j, sizeof v);
    s = cv[0] * v;
    for (int i = 1; i < NV; ++i) {
      std::memcpy(&v, x[i] + j, sizeof v);
      s += cv[i] * v;
    }
    std::memcpy(z + j, &s, sizeof s);
  }
  for (; j < n; ++j) {
    realtype t = c[0] * x[0][j];
    for (int i = 1; i < NV; ++i) t += c[i] * x[i][j];
    z[j] = t;
  }
}
LPESIM_ELEMENTWISE inline int linear_combination(int nv, realtype* c, N_Vector* X, N_Vector z) {
  if (nv < 1) return -1;
  const sunindextype n = len(z);
  realtype* zd = d(z);
  constexpr int kFused = 6;  // IDA's maximum order 5, plus 1
  const realtype* x[kFused];
  for (int i = 0; i < std::min(nv, kFused); ++i) x[i] = d(X[i]);
  switch (std::min(nv, kFused)) {
    case 1: combine<1>(c, x, zd, n); break;
    case 2: combine<2>(c, x, zd, n); break;
    case 3: combine<3>(c, x, zd, n); break;
    case 4: combine<4>(c, x, zd, n); break;
    case 5: combine<5>(c, x, zd, n); break;
    default: combine<6>(c, x, zd, n); break;
  }
  // More vectors than that (not from IDA): the rest one pass each, z no longer aliased by them.
  for (int i = kFused; i < nv; ++i) {
    const realtype* xi = d(X[i]);
    const realtype ci = c[i];
    for (sunindextype j = 0; j < n; ++j) zd[j] += ci * xi[j];
  }
  return 0;
}
// Z[i] = a[i] x + Y[i].
inline int scale_add_multi(int nv, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  if (nv < 1) return -1;
  const sunindextype n = len(x);
  for (int i = 0; i < nv; ++i)
    for (sunindextype j = 0; j < n; ++j) d(Z[i])[j] = a[i] * d(x)[j] + d(Y[i])[j];
  return 0;
}
inline int dot_prod_multi(int nv, N_Vector x, N_Vector* Y, realtype* out) {
  if (nv < 1) return -1;
  for (int i = 0; i < nv; ++i) out[i] = dot(x, Y[i]);
  return 0;
}
inline int linear_sum_vector_array(int nv, realtype a, N_Vector* X, realtype b, N_Vector* Y, N_Vector* Z) {
  if (nv < 1) return -1;
  for (int i = 0; i < nv; ++i) linear_sum(a, X[i], b, Y[i], Z[i]);
  return 0;
}
inline int scale_vector_array(int nv, realtype* c, N_Vector* X, N_Vector* Z) {
  if (nv < 1) return -1;
  for (int i = 0; i < nv; ++i) scale(c[i], X[i], Z[i]);
  return 0;
}
inline int const_vector_array(int nv, realtype c, N_Vector* Z) {
  if (nv < 1) return -1;
  for (int i = 0; i < nv; ++i) constant(c, Z[i]);
  return 0;
}
inline int wrms_norm_vector_array(int nv, N_Vector* X, N_Vector* W, realtype* out) {
  if (nv < 1) return -1;
  for (int i = 0; i < nv; ++i) out[i] = wrms_norm(X[i], W[i]);
  return 0;
}
inline int wrms_norm_mask_vector_array(int nv, N_Vector* X, N_Vector* W, N_Vector id, realtype* out) {
  if (nv < 1) return -1;
  for (int i = 0; i < nv; ++i) out[i] = wrms_norm_mask(X[i], W[i], id);
  return 0;
}

// Installs the operations above into v's table (which v's clones copy). The rest of the table
// (clone, destroy, constraint masks, ...) stays SUNDIALS' own.
inline void install(N_Vector v) {
  N_Vector_Ops o = v->ops;
  o->nvlinearsum = linear_sum;
  o->nvconst = constant;
  o->nvprod = prod;
  o->nvdiv = div;
  o->nvscale = scale;
  o->nvabs = abs;
  o->nvinv = inv;
  o->nvaddconst = add_const;
  o->nvdotprod = dot;
  o->nvmaxnorm = max_norm;
  o->nvwrmsnorm = wrms_norm;
  o->nvwrmsnormmask = wrms_norm_mask;
  o->nvmin = min;
  o->nvwl2norm = wl2_norm;
  o->nvl1norm = l1_norm;
  o->nvlinearcombination = linear_combination;
  o->nvscaleaddmulti = scale_add_multi;
  o->nvdotprodmulti = dot_prod_multi;
  o->nvlinearsumvectorarray = linear_sum_vector_array;
  o->nvscalevectorarray = scale_vector_array;
  o->nvconstvectorarray = const_vector_array;
  o->nvwrmsnormvectorarray = wrms_norm_vector_array;
  o->nvwrmsnormmaskvectorarray = wrms_norm_mask_vector_array;
  o->nvdotprodlocal = dot;
  o->nvmaxnormlocal = max_norm;
  o->nvminlocal = min;
  o->nvl1normlocal = l1_norm;
  o->nvwsqrsumlocal = wsqr_sum;
  o->nvwsqrsummasklocal = wsqr_sum_mask;
}

}  // namespace serial_ops

// A serial vector of length n whose arithmetic is compiled here (serial_ops), or a null handle.
inline Vector new_serial_vector(sunindextype n, SUNContext ctx) {
  N_Vector v = N_VNew_Serial(n, ctx);
  if (v) serial_ops::install(v);
  return Vector(v);
}

}  // namespace lpesim::solvers::sundials
