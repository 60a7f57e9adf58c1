# Physics only: knows nothing of solvers.
add_library(lpesim_model
  combustion_table.cpp
  engine_spec.cpp
  engine_input.cpp
  sizing.cpp
  engine_model.cpp
  prepared_ops.cpp
  engine_loader.cpp
  components/line.cpp
  components/valve.cpp
  components/stabilizer.cpp
  components/pump_element.cpp
  components/node.cpp
  components/chamber.cpp
  components/turbine.cpp
  components/starter.cpp
  components/shaft.cpp
)
target_include_directories(lpesim_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lpesim_model PUBLIC tomlplusplus::tomlplusplus)
