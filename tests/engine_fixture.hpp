#pragma once
// The reference engine, loaded and sized once per test binary.
#include <string>

#include "model/engine_input.hpp"
#include "model/engine_model.hpp"
#include "model/sizing.hpp"

namespace lpesim::testing {

inline std::string source_path(const std::string& rel) { return std::string(LPESIM_SOURCE_DIR) + "/" + rel; }

inline const model::EngineModel& reference_model() {
  static const model::EngineModel m = [] {
    model::EngineSpec s = model::read_engine_file(source_path("model/engines/re400.toml"));
    model::CombustionTable t = model::CombustionTable::load(s.table_path);
    model::size_engine(s, t);
    return model::EngineModel(s, t);
  }();
  return m;
}

}  // namespace lpesim::testing
