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

}  // namespace lpesim::solvers::sundials
