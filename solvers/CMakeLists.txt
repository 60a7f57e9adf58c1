# Numerics only: knows nothing of engines (sees solvers/ alone: cmake/lpesimLayers.cmake).
add_library(lpesim_solvers STATIC
  report.cpp
  linearize.cpp
  options.cpp
  algebraic_solver.cpp
  registry.cpp
  nested/plan.cpp
  nested/nested_solver.cpp
  nested/tearing.cpp
  integrators/embedded_rk.cpp
  integrators/rosenbrock.cpp
  backends/broyden.cpp
  backends/ceres.cpp
  backends/homotopy.cpp
  backends/ida.cpp
  backends/kinsol.cpp
  backends/line_search.cpp
  backends/list.cpp
  backends/minpack.cpp
  backends/newton.cpp
  backends/nlopt.cpp
  backends/ptc.cpp
  backends/klu_replay.cpp
  backends/sparse_lu.cpp
)
add_library(lpesim::solvers ALIAS lpesim_solvers)
set_target_properties(lpesim_solvers PROPERTIES EXPORT_NAME solvers)
lpesim_layer_include_tree(lpesim_solvers PUBLIC solvers)
# PUBLIC: solvers/backends/sparse_lu.hpp includes Eigen. Every other library is used in .cpp
# files only (no header of solvers/ includes ceres, nlopt, cminpack, SUNDIALS or btf.h; klu.h only
# backends/klu_replay.hpp, whose interface is KLU's factorisation, included by ida.cpp and its test).
# KLU (sparse_lu.cpp) through SUNDIALS' own imported target SUNDIALS::KLU (the libklu, libamd,
# libcolamd, libbtf and libsuitesparseconfig SUNDIALS was built with; Debian's libsuitesparse-dev).
target_link_libraries(lpesim_solvers
  PUBLIC Eigen3::Eigen
  PRIVATE Ceres::ceres NLopt::nlopt PkgConfig::CMINPACK SuiteSparse::BTF
          SUNDIALS::kinsol_shared SUNDIALS::ida_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixdense_shared SUNDIALS::sunmatrixsparse_shared
          SUNDIALS::sunlinsoldense_shared SUNDIALS::sunlinsolklu_shared SUNDIALS::KLU)
