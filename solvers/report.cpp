#include "solvers/report.hpp"

#include <cstdio>

namespace lpesim::solvers {

const char* termination_name(Termination t) {
  switch (t) {
    case Termination::Converged: return "converged";
    case Termination::NoConvergence: return "no_convergence";
    case Termination::MaxIterations: return "max_iterations";
    case Termination::MaxEvaluations: return "max_evaluations";
    case Termination::WallTime: return "wall_time";
    case Termination::Stagnation: return "stagnation";
    case Termination::SingularJacobian: return "singular_jacobian";
    case Termination::InvalidValue: return "invalid_value";
    case Termination::InvalidInput: return "invalid_input";
    case Termination::LibraryError: return "library_error";
  }
  return "unknown";
}

void SolveReport::conclude(Termination why_not, std::string words) {
  termination = converged ? Termination::Converged : why_not;
  reason = std::move(words);
}

std::string SolveReport::brief() const {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: %d iterations, %d residual and %d Jacobian evaluations, |r|max %.3e, %.3g s (%s)",
                termination_name(termination), iterations, residual_evaluations, jacobian_evaluations, residual_norm,
                wall_time_s, reason.c_str());
  return buf;
}

std::string SolveReport::full() const {
  char buf[768];
  std::snprintf(buf, sizeof buf,
                "termination            %s\nreason                 %s\niterations             %d\n"
                "residual evaluations   %d\nJacobian evaluations   %d\nlinear solves          %d\n"
                "|r|max at the result   %.6e\nwall time              %.6g s\n",
                termination_name(termination), reason.c_str(), iterations, residual_evaluations, jacobian_evaluations,
                linear_solves, residual_norm, wall_time_s);
  std::string s = buf;
  if (steps > 0 || t_reached != 0) {
    std::snprintf(buf, sizeof buf,
                  "t reached              %.9g s\nsteps                  %d\nerror test failures    %d\n"
                  "convergence failures   %d\nevents                 %d\nre-initialisations     %d\n",
                  t_reached, steps, error_test_failures, nonlinear_convergence_failures, events, reinitialisations);
    s += buf;
  }
  return s;
}

void SolveReport::reset() {
  std::string words = std::move(reason);
  *this = SolveReport{};
  words.clear();
  reason = std::move(words);
}

void SolveReport::accumulate(const SolveReport& o) {
  iterations += o.iterations;
  residual_evaluations += o.residual_evaluations;
  jacobian_evaluations += o.jacobian_evaluations;
  linear_solves += o.linear_solves;
  wall_time_s += o.wall_time_s;
  if (o.residual_norm > residual_norm) residual_norm = o.residual_norm;
}

}  // namespace lpesim::solvers
