# Wires model and solvers: adapters, the time loops, the CLI, benchmarks.
add_library(lpesim_experiments STATIC
  engine_system.cpp
  history.cpp
  euler_run.cpp
  ida_run.cpp
  run.cpp
)
target_include_directories(lpesim_experiments PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lpesim_experiments PUBLIC lpesim_model lpesim_solvers)

add_executable(lpesim lpesim_main.cpp)
target_link_libraries(lpesim PRIVATE lpesim_experiments)
set_target_properties(lpesim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
