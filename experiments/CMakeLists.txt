# Wires model and solvers: adapters, the time loops, the CLI, benchmarks.
add_library(lpesim_experiments STATIC
  engine_system.cpp
  history.cpp
  number_text.cpp
  euler_run.cpp
  time_grid.cpp
  adaptive_run.cpp
  ida_run.cpp
  engine_dae.cpp
  run.cpp
  diagnose.cpp
  linearize.cpp
  nls_suite.cpp
  nls/mgh_problems.cpp
  nls/engine_cases.cpp
  scenario.cpp
  study.cpp
  study_fingerprint.cpp
  study_sweep.cpp
  study_metrics.cpp
  study_process.cpp
  study_population.cpp
  study_mpi.cpp
)
add_library(lpesim::experiments ALIAS lpesim_experiments)
set_target_properties(lpesim_experiments PROPERTIES EXPORT_NAME experiments)
lpesim_layer_include_tree(lpesim_experiments PUBLIC experiments)
# PUBLIC: the headers of experiments/ include model/ and solvers/ headers. PRIVATE: Ceres' Jet
# (engine_system.cpp, nls/mgh_problems.cpp), Eigen's dense LU (diagnose.cpp) and nlohmann_json
# (the JSON files: history.cpp, linearize.cpp), in .cpp only.
target_link_libraries(lpesim_experiments
  PUBLIC lpesim::model lpesim::solvers
  PRIVATE Ceres::ceres Eigen3::Eigen nlohmann_json::nlohmann_json)

# Compiled sequences (model/compiled_sequences.hpp): lpesim_codegen runs these engines' nominal
# start-ups and writes their nested plans' sequences as straight-line C++, which the programs
# link (an OBJECT library, so that the table's registration comes with it). Sequences of other
# shapes (other engines, modes these start-ups do not visit) run through the interpreter, with
# the same bits.
set(LPESIM_COMPILED_ENGINES
    "${PROJECT_SOURCE_DIR}/model/engines/re400.toml;${PROJECT_SOURCE_DIR}/model/engines/re400_pc_control.toml;${PROJECT_SOURCE_DIR}/model/engines/re400_regulator.toml;${PROJECT_SOURCE_DIR}/model/engines/pressure_fed.toml;${PROJECT_SOURCE_DIR}/model/engines/twin_chamber.toml"
    CACHE STRING "Engine files whose start-ups' nested sequences are compiled into the programs")
if(LPESIM_COMPILED_SEQUENCES)
  add_executable(lpesim_codegen codegen_main.cpp)
  target_link_libraries(lpesim_codegen PRIVATE lpesim::experiments)
  set(compiled_sequences_cpp ${PROJECT_BINARY_DIR}/generated/compiled_sequences.cpp)
  add_custom_command(
    OUTPUT ${compiled_sequences_cpp}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/generated
    COMMAND lpesim_codegen ${compiled_sequences_cpp} ${LPESIM_COMPILED_ENGINES}
    DEPENDS lpesim_codegen ${LPESIM_COMPILED_ENGINES}
    COMMENT "Compiling the nested plans' sequences of the engines' start-ups"
    VERBATIM)
  add_library(lpesim_compiled_sequences OBJECT ${compiled_sequences_cpp})
  target_link_libraries(lpesim_compiled_sequences PRIVATE lpesim::model)
else()
  add_library(lpesim_compiled_sequences INTERFACE)  # nothing: the interpreter runs every sequence
endif()

add_executable(lpesim lpesim_main.cpp)
target_link_libraries(lpesim PRIVATE lpesim::experiments lpesim_compiled_sequences)
# The study's defaults (engine, scenarios, sweep, plot script) are the source tree's.
target_compile_definitions(lpesim_experiments PRIVATE LPESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(lpesim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# The study's MPI transport (study_mpi.hpp), the one file that includes <mpi.h>: the module
# liblpesim_mpi.so beside the program, which loads it when a study asks for MPI
# (mpi_module.cpp); lpesim::experiments and every other lpesim process stay free of MPI.
if(LPESIM_MPI)
  add_library(lpesim_study_mpi MODULE study_mpi_transport.cpp)
  lpesim_layer_include_tree(lpesim_study_mpi PRIVATE experiments)
  target_link_libraries(lpesim_study_mpi PRIVATE MPI::MPI_CXX)
  set_target_properties(lpesim_study_mpi PROPERTIES OUTPUT_NAME lpesim_mpi PREFIX lib
                        LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  target_sources(lpesim PRIVATE mpi_module.cpp)
  target_link_libraries(lpesim PRIVATE ${CMAKE_DL_LIBS})
  # Where an installed program finds it: from bin/ to lib/lpesim/ (GNUInstallDirs' names).
  file(RELATIVE_PATH mpi_module_reldir "/${CMAKE_INSTALL_BINDIR}" "/${CMAKE_INSTALL_LIBDIR}/lpesim")
  target_compile_definitions(lpesim PRIVATE LPESIM_HAVE_MPI=1 LPESIM_MPI_MODULE_RELDIR="${mpi_module_reldir}")
  add_dependencies(lpesim lpesim_study_mpi)  # `cmake --build --target lpesim` makes both
  install(TARGETS lpesim_study_mpi LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}/lpesim")
endif()

# Speed: the model and the nested step and start-up; one step per back end, side by side.
if(LPESIM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(lpesim_bench benchmarks/bench_engine.cpp)
  # SUNDIALS::KLU: BM_KluRefactor and BM_KluTransposedSolve call KLU beside its replay.
  target_link_libraries(lpesim_bench PRIVATE lpesim::experiments lpesim_compiled_sequences benchmark::benchmark_main
                        SUNDIALS::KLU)
  add_executable(lpesim_bench_backends benchmarks/bench_backends.cpp)
  target_link_libraries(lpesim_bench_backends PRIVATE lpesim::experiments lpesim_compiled_sequences benchmark::benchmark)
  foreach(b lpesim_bench lpesim_bench_backends)
    target_compile_definitions(${b} PRIVATE LPESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    set_target_properties(${b} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  endforeach()
endif()
