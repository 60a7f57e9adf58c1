#pragma once
// A liquid network as the nested back end sees it: elements between nodes, each with the
// unknowns of its flows and pressure drop and the equations that define them. A system that
// has one offers it through the FlowNetwork capability (algebraic_system.hpp); nothing here
// knows of engines (the experiments layer copies a model's network into it).
#include <string>
#include <utility>
#include <vector>

namespace lpesim::solvers {

struct FlowGraph {
  struct Element {
    std::string name;
    int from = -1, to = -1;
    int m_in = -1, m_out = -1, dp = -1;
    int flow_eq = -1, dp_eq = -1, outflow_eq = -1;
    std::vector<std::pair<int, int>> internal;  // (eq, var) from the flow, before flow_eq
    bool active = false, filled = false;        // liquid at the inlet; liquid through it
  };
  struct Node {
    std::string name;
    bool boundary = false, source = false, wet = false;
    int p_var = -1, eq = -1, in_elem = -1;
    std::vector<int> out_elems;
  };
  std::vector<Element> elements;
  std::vector<Node> nodes;
  std::vector<std::pair<int, int>> definitions;  // every other equation and the unknown it defines
};

}  // namespace lpesim::solvers
