# Physics only: knows nothing of solvers (sees model/ alone: cmake/lpesimLayers.cmake).
add_library(lpesim_model STATIC
  combustion_table.cpp
  engine_spec.cpp
  engine_input.cpp
  sizing.cpp
  engine_model.cpp
  prepare_ops.cpp
  prepared_ops.cpp
  compiled_sequences.cpp
  constant_partials.cpp
  hybrid.cpp
  controller.cpp
  engine_loader.cpp
  components/line.cpp
  components/valve.cpp
  components/stabilizer.cpp
  components/regulator.cpp
  components/pump_element.cpp
  components/node.cpp
  components/chamber.cpp
  components/turbine.cpp
  components/starter.cpp
  components/shaft.cpp
)
add_library(lpesim::model ALIAS lpesim_model)
set_target_properties(lpesim_model PROPERTIES EXPORT_NAME model)
lpesim_layer_include_tree(lpesim_model PUBLIC model)
# PUBLIC: model/toml_reader.hpp includes <toml++/toml.h> (experiments/ reads scenarios with it).
target_link_libraries(lpesim_model PUBLIC tomlplusplus::tomlplusplus)
