#pragma once
// The list of back ends, for `lpesim solvers` and for choosing one by name.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "solvers/algebraic_solver.hpp"
#include "solvers/options.hpp"

namespace lpesim::solvers {

enum class BackendKind { Nested, Algebraic, Dae };

struct BackendInfo {
  std::string name;
  BackendKind kind;
  std::string summary;               // one line for `lpesim solvers`
  std::vector<OptionDoc> options;    // every option declared once: type, default, allowed values, meaning
  // For Algebraic back ends: builds one from checked options. Empty for the others.
  std::function<std::unique_ptr<AlgebraicSolver>(const OptionMap&)> make;
  // For back ends without make (ida): reads the options as a run would, throwing OptionError.
  std::function<void(const OptionMap&)> read_options;
};

// Checks options for back end b before anything runs (after ceres::Solver::Options::IsValid):
// unknown keys (naming the nearest known one), every value against its declaration (type,
// range, allowed values), then the back end's own checks of values together. Throws
// OptionError naming the back end, the key, the value and what is allowed.
void check_options(const BackendInfo& b, const OptionMap& o);

const std::vector<BackendInfo>& backends();
const BackendInfo* find_backend(const std::string& name);

}  // namespace lpesim::solvers
