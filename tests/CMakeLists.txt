find_package(GTest REQUIRED)
include(GoogleTest)

# Engine tests: the whole tree (tests/ sees every layer through lpesim_experiments).
add_executable(lpesim_tests
  adaptive_engine_test.cpp
  backends_engine_test.cpp
  chamber_test.cpp
  components_test.cpp
  constant_partials_test.cpp
  control_test.cpp
  design_point_test.cpp
  engines_test.cpp
  diagnose_test.cpp
  global_startup_test.cpp
  hybrid_test.cpp
  ida_engine_test.cpp
  input_test.cpp
  jacobian_test.cpp
  jacobian_width_test.cpp
  linearize_engine_test.cpp
  mgh_problems_test.cpp
  nested_engine_test.cpp
  nested_general_engine_test.cpp
  number_text_test.cpp
  regulator_test.cpp
  residual_ops_test.cpp
  compiled_sequences_test.cpp
  robustness_test.cpp
  scenario_test.cpp
  sparse_lu_engine_test.cpp
  study_metrics_test.cpp
  study_test.cpp
  study_population_test.cpp
  summary_json_test.cpp
  table_input_test.cpp
  time_grid_test.cpp
)
lpesim_layer_include_tree(lpesim_tests PRIVATE tests)
# nlohmann_json: the tests parse summary.json as a reader would.
target_link_libraries(lpesim_tests PRIVATE lpesim::experiments lpesim_compiled_sequences GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_compile_definitions(lpesim_tests PRIVATE LPESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                               LPESIM_BINARY_DIR="${PROJECT_BINARY_DIR}"
                                               LPESIM_COMPILED_SEQUENCES=$<BOOL:${LPESIM_COMPILED_SEQUENCES}>)
add_dependencies(lpesim_tests lpesim)  # the study tests run the program itself
if(LPESIM_MPI AND MPIEXEC_EXECUTABLE)
  # study_population_test.cpp runs `mpirun -n 2 lpesim study --engines ...`.
  target_compile_definitions(lpesim_tests PRIVATE LPESIM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
gtest_discover_tests(lpesim_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# Solver-only tests: small problems with known roots, no engine (they see solvers/ and tests/
# alone: an include of model/ does not compile).
add_executable(lpesim_solver_tests
  solvers/algebraic_backend_suite_test.cpp
  solvers/bounds_test.cpp
  solvers/ceres_test.cpp
  solvers/embedded_rk_test.cpp
  solvers/rosenbrock_test.cpp
  solvers/homotopy_test.cpp
  solvers/ida_klu_test.cpp
  solvers/ida_test.cpp
  solvers/klu_replay_test.cpp
  solvers/kinsol_test.cpp
  solvers/linearize_test.cpp
  solvers/max_norm_test.cpp
  solvers/minpack_test.cpp
  solvers/nan_region_test.cpp
  solvers/nested_budget_test.cpp
  solvers/nested_exact_rows_test.cpp
  solvers/nested_plan_test.cpp
  solvers/nested_tearing_test.cpp
  solvers/newton_test.cpp
  solvers/nlopt_test.cpp
  solvers/option_defaults_test.cpp
  solvers/options_test.cpp
  solvers/ptc_test.cpp
  solvers/report_test.cpp
  solvers/sparse_lu_test.cpp
  solvers/time_varying_system_test.cpp
)
lpesim_layer_include_tree(lpesim_solver_tests PRIVATE tests)
target_link_libraries(lpesim_solver_tests PRIVATE lpesim::solvers GTest::gtest_main SUNDIALS::KLU)
target_compile_definitions(lpesim_solver_tests PRIVATE LPESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(lpesim_solver_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# The arrows: every forbidden include fails to compile, and no include climbs out by "..".
add_subdirectory(arrows)
add_test(NAME Arrows.by_text COMMAND ${CMAKE_COMMAND} -DLPESIM_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                                     -P ${PROJECT_SOURCE_DIR}/cmake/check_arrows.cmake)
# Listed sources, kept complete: a .cpp in no CMakeLists.txt fails this test.
add_test(NAME Sources.all_listed COMMAND ${CMAKE_COMMAND} -DLPESIM_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                                         -P ${PROJECT_SOURCE_DIR}/cmake/check_sources.cmake)
# The build's generator of compiled sequences (experiments/codegen_main.cpp) refuses, exit 2 and
# nothing written, a call without engines and an engine file that does not load.
if(TARGET lpesim_codegen)
  add_test(NAME Codegen.RefusesWhatItCannotCompile
           COMMAND sh -c "out=\"$1\"; rm -f \"$out\"; \"$0\" \"$out\"; a=$?; \"$0\" \"$out\" /nonexistent/engine.toml; b=$?; \
  test $a -eq 2 && test $b -eq 2 && test ! -e \"$out\""
                   $<TARGET_FILE:lpesim_codegen> ${CMAKE_CURRENT_BINARY_DIR}/codegen_refused.cpp)
endif()
