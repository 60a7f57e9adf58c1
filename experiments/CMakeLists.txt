# Wires model and solvers: adapters, the time loop, the CLI, benchmarks.
add_library(lpesim_experiments STATIC placeholder.cpp)
target_include_directories(lpesim_experiments PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lpesim_experiments PUBLIC lpesim_model lpesim_solvers)
