# Numerics only: knows nothing of engines.
file(GLOB LPESIM_BACKEND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/backends/*.cpp)
add_library(lpesim_solvers
  report.cpp
  linearize.cpp
  options.cpp
  algebraic_solver.cpp
  registry.cpp
  nested/plan.cpp
  nested/nested_solver.cpp
  nested/tearing.cpp
  ${LPESIM_BACKEND_SOURCES}
)
target_include_directories(lpesim_solvers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lpesim_solvers PUBLIC
  Eigen3::Eigen Ceres::ceres NLopt::nlopt PkgConfig::CMINPACK
  SUNDIALS::kinsol_shared SUNDIALS::ida_shared SUNDIALS::nvecserial_shared
  SUNDIALS::sunmatrixdense_shared SUNDIALS::sunmatrixsparse_shared
  SUNDIALS::sunlinsoldense_shared SUNDIALS::sunlinsolklu_shared)

# SuiteSparse's BTF (block triangular form, for the nested back end's plans from the incidence;
# Debian's libsuitesparse-dev, the package KLU comes from). No pkg-config file there: found by name.
find_path(BTF_INCLUDE_DIR btf.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(BTF_LIBRARY btf REQUIRED)
target_include_directories(lpesim_solvers PRIVATE ${BTF_INCLUDE_DIR})
target_link_libraries(lpesim_solvers PRIVATE ${BTF_LIBRARY})
