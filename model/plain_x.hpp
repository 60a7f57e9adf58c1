#pragma once
// The accessor of the templated residuals on plain doubles: unknowns x, states y.
namespace lpesim::model {

struct PlainX {
  const double* x;
  const double* yv;
  double u(int i) const { return x[i]; }
  double y(int k) const { return yv[k]; }
};

}  // namespace lpesim::model
