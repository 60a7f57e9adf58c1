#pragma once
// The reference engine, loaded and sized once per test binary.
#include <filesystem>
#include <string>

#include <unistd.h>

#include "model/engine_input.hpp"
#include "model/engine_model.hpp"
#include "model/sizing.hpp"

namespace lpesim::testing {

inline std::string source_path(const std::string& rel) { return std::string(LPESIM_SOURCE_DIR) + "/" + rel; }

// A folder of this test process under the system's temporary directory (created): tests write
// there, never into the source tree.
inline std::string scratch_path(const std::string& rel) {
  const auto p = std::filesystem::temp_directory_path() / ("lpesim-tests-" + std::to_string(::getpid())) / rel;
  std::filesystem::create_directories(p);
  return p.string();
}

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
