#pragma once
// The plan of nested single-variable Newton loops, built from a liquid network by following
// the liquid (the paper's algorithm, steps 1-6). The nesting is data: a list of steps, each
// either "solve equation e for unknown v" or a loop that iterates one unknown (the flow into
// the loop's first element, equivalent through Eq. 26 to the paper's pump-inlet pressure) until
// its closing equation holds (the pressure where the loop ends, or the mass balance at the
// dividing node that ends it, each branch of which is a loop nested inside).
//
// Loop ends move as elements fill: a loop ends at the exit of the element being filled, whose
// exit sits at the downstream pressure (assumption 18). Nothing here knows of engines.
#include <stdexcept>
#include <string>
#include <vector>

#include "solvers/algebraic_system.hpp"
#include "solvers/flow_graph.hpp"

namespace lpesim::solvers::nested {

// The network a plan follows (flow_graph.hpp).
using FlowGraph = solvers::FlowGraph;

struct Step {
  enum Kind { Assign, Loop } kind = Assign;
  int eq = -1, var = -1;  // Assign: solve eq for var; Loop: var unused
  int loop = -1;          // Loop: index into Plan::loops
};

struct Loop {
  int var = -1, closing_eq = -1, depth = 0;
  int in_var = -1;  // the pressure where the loop starts, if an unknown (a dividing node)
  std::vector<Step> body;
  std::string description;
};

struct Plan {
  std::vector<Step> steps;  // in order: before the network, the network, after it
  std::vector<Loop> loops;
  int n_assign = 0;
  std::string describe(const AlgebraicSystem& sys) const;
};

class PlanError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws PlanError if the network is not a forest of trees from its sources, or if the
// definitions cannot be ordered.
Plan build_plan(const FlowGraph& g, const AlgebraicSystem& sys);

}  // namespace lpesim::solvers::nested
