# Numerics only: knows nothing of engines.
file(GLOB LPESIM_BACKEND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/backends/*.cpp)
add_library(lpesim_solvers
  report.cpp
  options.cpp
  algebraic_solver.cpp
  registry.cpp
  nested/plan.cpp
  nested/nested_solver.cpp
  ${LPESIM_BACKEND_SOURCES}
)
target_include_directories(lpesim_solvers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lpesim_solvers PUBLIC
  Eigen3::Eigen Ceres::ceres NLopt::nlopt PkgConfig::CMINPACK
  SUNDIALS::kinsol_shared SUNDIALS::ida_shared SUNDIALS::nvecserial_shared
  SUNDIALS::sunmatrixdense_shared SUNDIALS::sunmatrixsparse_shared
  SUNDIALS::sunlinsoldense_shared SUNDIALS::sunlinsolklu_shared)
