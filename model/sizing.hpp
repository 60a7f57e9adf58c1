#pragma once
// The sizing step: derives the coefficients (Cd*A of every orifice and valve, pump A/B/C,
// throat areas, nozzle area ratio, the GG temperature correction, the stabilizer's spring and
// preload, the starter throat) from the design-point table, so that the design point is an
// exact steady state of the model. Coefficients given in the input are kept as given.
#include <string>

#include "model/combustion_table.hpp"
#include "model/engine_spec.hpp"

namespace lpesim::model {

// Throws InputError naming the element/key when the design data are inconsistent
// (missing node pressure, non-positive drop across an orifice, unreachable design thrust...).
void size_engine(EngineSpec& spec, const CombustionTable& table);

// Propellant of each element and node, traced from its tank; design flow and drop per element.
std::string propellant_of_element(const EngineSpec& spec, const ElementSpec& e);

}  // namespace lpesim::model
