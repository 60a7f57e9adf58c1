#pragma once
// The linear state-space model of a semi-explicit DAE about a point, for control design:
//   y' = x[rate(k)]  (states y; each rate is an algebraic unknown)
//   0  = g(x, y)     (the algebraic equations, x the unknowns)
// Some unknowns are inputs u: each is set by an equation of its own that depends on nothing
// else (a valve command: opening = schedule(t)); that equation is dropped and the unknown
// becomes an input. The rest of x is eliminated through the implicit function theorem,
//   dx_r = -G_xr^-1 (G_y dy + G_u du),
// so A = S dx_r/dy, B = S dx_r/du (S picks the rates), and an output that is an unknown gets
// its row of dx_r/dy, dx_r/du (C, D), one that is a state a unit row of C. States whose row of
// [A B] vanishes at the point are frozen there (an element already full, a diaphragm resting
// on a stop): they are left out, so that A holds only the dynamics that are really there.
// Nothing here knows of engines.
#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace lpesim::solvers {

struct DaeJacobians {
  Eigen::MatrixXd Gx;  // dg/dx, square (equations x unknowns)
  Eigen::MatrixXd Gy;  // dg/dy (equations x states)
  std::vector<int> rate_var;  // rate_var[k]: the unknown that is state k's rate
  std::vector<double> state_scale;  // typical size of each state (for the frozen-state test)
  std::vector<double> var_scale;    // typical size of each unknown: the elimination works on
                                    // unknowns in these units, so a rank is not judged on units
};

struct LinearOutput {
  int var = -1, state = -1;  // an unknown or a state
};

struct LinearModel {
  std::vector<int> states;  // the states kept (indices into y), in order
  std::vector<int> frozen;  // the states left out
  Eigen::MatrixXd A, B, C, D;
  std::vector<std::complex<double>> poles;  // eigenvalues of A
  Eigen::MatrixXd dc_gain;  // D - C A^-1 B (empty if A is singular)
};

// inputs: unknowns that become inputs; throws std::invalid_argument (naming the unknown's
// index) if one is not set by an equation of its own, or if the rest of the system is singular.
LinearModel linearize_dae(const DaeJacobians& j, const std::vector<int>& inputs, const std::vector<LinearOutput>& outputs);

}  // namespace lpesim::solvers
