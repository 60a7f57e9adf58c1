# Wires model and solvers: adapters, the time loops, the CLI, benchmarks.
add_library(lpesim_experiments STATIC
  engine_system.cpp
  history.cpp
  euler_run.cpp
  ida_run.cpp
  engine_dae.cpp
  run.cpp
)
target_include_directories(lpesim_experiments PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lpesim_experiments PUBLIC lpesim_model lpesim_solvers)

add_executable(lpesim lpesim_main.cpp)
target_link_libraries(lpesim PRIVATE lpesim_experiments)
set_target_properties(lpesim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

file(GLOB LPESIM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cpp)
add_executable(lpesim_bench ${LPESIM_BENCH_SOURCES})
target_link_libraries(lpesim_bench PRIVATE lpesim_experiments benchmark::benchmark)
target_compile_definitions(lpesim_bench PRIVATE LPESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(lpesim_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
