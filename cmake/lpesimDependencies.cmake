# What the lpesim libraries need, in one place: read by the top-level CMakeLists.txt (a missing
# package is a configure error) and, installed, by lpesimConfig.cmake (a missing package makes
# find_package(lpesim) fail with the name of what is missing). The libraries are static, so a
# consumer links their PRIVATE dependencies too and needs every one of them found.
# Debian 12 packages, never vendored (scripts/setup.sh installs them).
include(CMakeFindDependencyMacro)

macro(_lpesim_dependency)
  if(LPESIM_DEPENDENCIES_FOR_CONSUMER)
    find_dependency(${ARGN})
  else()
    find_package(${ARGN} REQUIRED)
  endif()
endmacro()

_lpesim_dependency(tomlplusplus)              # model/toml_reader.hpp: PUBLIC to lpesim::model
_lpesim_dependency(Eigen3 3.4 NO_MODULE)      # solvers/backends/sparse_lu.hpp: PUBLIC to lpesim::solvers
_lpesim_dependency(Ceres)                     # ceres back end; Jets in experiments/ (PRIVATE)
_lpesim_dependency(NLopt)                     # nlopt back end (PRIVATE)
_lpesim_dependency(SUNDIALS)                  # KINSOL, IDA, KLU (PRIVATE)
_lpesim_dependency(nlohmann_json 3)          # summary.json, linearization.json in experiments/ (PRIVATE)
_lpesim_dependency(PkgConfig)

# cminpack (PRIVATE): Debian's has only a pkg-config file.
if(LPESIM_DEPENDENCIES_FOR_CONSUMER)
  pkg_check_modules(CMINPACK QUIET IMPORTED_TARGET cminpack)
  if(NOT TARGET PkgConfig::CMINPACK)
    set(${CMAKE_FIND_PACKAGE_NAME}_NOT_FOUND_MESSAGE "lpesim needs cminpack (pkg-config module cminpack)")
    set(${CMAKE_FIND_PACKAGE_NAME}_FOUND FALSE)
    return()
  endif()
else()
  pkg_check_modules(CMINPACK REQUIRED IMPORTED_TARGET cminpack)
endif()

# SuiteSparse's BTF (PRIVATE, the nested back end's block triangular form; Debian's
# libsuitesparse-dev, the package KLU comes from). SuiteSparse 7 exports SuiteSparse::BTF
# itself; Debian 12's 5.12 has no CMake or pkg-config file, so it is found by name and given
# the same target name.
if(NOT TARGET SuiteSparse::BTF)
  find_package(BTF CONFIG QUIET)
endif()
if(NOT TARGET SuiteSparse::BTF)
  find_path(LPESIM_BTF_INCLUDE_DIR btf.h PATH_SUFFIXES suitesparse)
  find_library(LPESIM_BTF_LIBRARY btf)
  if(NOT LPESIM_BTF_INCLUDE_DIR OR NOT LPESIM_BTF_LIBRARY)
    if(LPESIM_DEPENDENCIES_FOR_CONSUMER)
      set(${CMAKE_FIND_PACKAGE_NAME}_NOT_FOUND_MESSAGE "lpesim needs SuiteSparse's BTF (btf.h, libbtf)")
      set(${CMAKE_FIND_PACKAGE_NAME}_FOUND FALSE)
      return()
    endif()
    message(FATAL_ERROR "SuiteSparse's BTF not found (btf.h, libbtf; Debian: libsuitesparse-dev)")
  endif()
  add_library(SuiteSparse::BTF UNKNOWN IMPORTED)
  set_target_properties(SuiteSparse::BTF PROPERTIES
    IMPORTED_LOCATION "${LPESIM_BTF_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${LPESIM_BTF_INCLUDE_DIR}")
endif()
