#pragma once
// Input file -> sized, built model. Every failure is an InputError naming file, line and key.
#include <memory>
#include <string>

#include "model/engine_model.hpp"

namespace lpesim::model {

std::unique_ptr<EngineModel> load_engine(const std::string& path);

}  // namespace lpesim::model
