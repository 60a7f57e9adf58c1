cmake_minimum_required(VERSION 3.22)
project(lpesim VERSION 0.1 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra -Wpedantic -Wno-unused-parameter)
option(LPESIM_WERROR "Treat compiler warnings as errors" OFF)
if(LPESIM_WERROR)
  add_compile_options(-Werror)
  # GCC 12's -Wrestrict fires on std::string concatenation inlined from libstdc++ itself (GCC
  # bug 105329, a false positive): reported, not fatal.
  # GCC 12 also reports libstdc++'s own std::function inside std::regex as maybe-uninitialized
  # when built with the sanitizers (GCC's manual warns that -fsanitize=... makes such false
  # warnings): both stay warnings, every other warning is an error.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    add_compile_options(-Wno-error=restrict -Wno-error=maybe-uninitialized)
  endif()
endif()

# Tests (GoogleTest) and benchmarks (Google Benchmark) are optional: with -DBUILD_TESTING=OFF
# neither is looked for; the libraries, the lpesim program and the package need neither.
include(CTest)
include(CMakeDependentOption)
cmake_dependent_option(LPESIM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON "BUILD_TESTING" OFF)
option(LPESIM_FUZZ "Build the libFuzzer targets in fuzz/ (clang only)" OFF)
# The nested plans' sequences of LPESIM_COMPILED_ENGINES generated as C++ and linked into the
# programs (model/compiled_sequences.hpp): the same results, a sixth less time. OFF: every
# sequence runs through the interpreter (the sanitizer build of CI: the generated file takes some
# three minutes to compile under AddressSanitizer, against 13 s at -O3).
option(LPESIM_COMPILED_SEQUENCES "Compile the engines' nested sequences into the programs" ON)

include(GNUInstallDirs)
include(cmake/lpesimDependencies.cmake)
include(cmake/lpesimLayers.cmake)

# MPI for the Monte Carlo at scale across machines (`mpirun -n N lpesim study --engines ...`,
# experiments/study_mpi.hpp): ON when an MPI for C++ is found (Debian's libopenmpi-dev). Only
# the lpesim program's transport links it; the libraries and their package do not need it.
find_package(MPI COMPONENTS CXX QUIET)
option(LPESIM_MPI "Build lpesim study's MPI transport (mpirun -n N lpesim study --engines N)" ${MPI_CXX_FOUND})
if(LPESIM_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "LPESIM_MPI is ON but no MPI for C++ was found (Debian: apt-get install libopenmpi-dev openmpi-bin)")
endif()

add_subdirectory(model)
add_subdirectory(solvers)
add_subdirectory(experiments)

# The umbrella: every layer (experiments links the other two PUBLIC).
add_library(lpesim_lpesim INTERFACE)
target_link_libraries(lpesim_lpesim INTERFACE lpesim::experiments)
set_target_properties(lpesim_lpesim PROPERTIES EXPORT_NAME lpesim)
add_library(lpesim::lpesim ALIAS lpesim_lpesim)

if(LPESIM_FUZZ)
  add_subdirectory(fuzz)
endif()
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

# Install: headers under include/lpesim/ (the same "model/...", "solvers/...",
# "experiments/..." paths the sources use), the static libraries, the lpesim program, the
# reference engine with its data, and the package lpesimConfig.cmake for find_package(lpesim).
set(LPESIM_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/lpesim")
set(LPESIM_INSTALL_DATADIR "${CMAKE_INSTALL_DATADIR}/lpesim")
install(DIRECTORY model DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/lpesim" FILES_MATCHING PATTERN "*.hpp"
        PATTERN "data" EXCLUDE PATTERN "engines" EXCLUDE)
install(DIRECTORY solvers DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/lpesim" FILES_MATCHING PATTERN "*.hpp")
install(DIRECTORY experiments DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/lpesim" FILES_MATCHING PATTERN "*.hpp"
        PATTERN "benchmarks" EXCLUDE PATTERN "scenarios" EXCLUDE PATTERN "study" EXCLUDE)
install(TARGETS lpesim_model lpesim_solvers lpesim_experiments lpesim_lpesim EXPORT lpesimTargets
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}"
        LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}"
        INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/lpesim")
install(TARGETS lpesim RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
install(DIRECTORY model/engines model/data DESTINATION "${LPESIM_INSTALL_DATADIR}")
install(EXPORT lpesimTargets NAMESPACE lpesim:: DESTINATION "${LPESIM_INSTALL_CMAKEDIR}")

include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/lpesimConfig.cmake.in "${PROJECT_BINARY_DIR}/lpesimConfig.cmake"
  INSTALL_DESTINATION "${LPESIM_INSTALL_CMAKEDIR}" PATH_VARS LPESIM_INSTALL_DATADIR)
# 0.x: a minor version may break the API.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/lpesimConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/lpesimConfig.cmake" "${PROJECT_BINARY_DIR}/lpesimConfigVersion.cmake"
              cmake/lpesimDependencies.cmake
        DESTINATION "${LPESIM_INSTALL_CMAKEDIR}")
