# The arrows, enforced by the compiler. Sources write #include "model/...", "solvers/...",
# "experiments/..."; no target sees the repository root. Each layer gets its own include tree
# in the build directory, ${PROJECT_BINARY_DIR}/include/<layer>/<layer>, a symbolic link to
# the source folder, so that a target sees exactly the layers it links: lpesim_model sees
# model/ alone, lpesim_solvers solvers/ alone, lpesim_experiments both of them (by linking) and
# experiments/. An include of a layer a target does not link is "No such file or directory"
# (tests/arrows/ proves it for every forbidden arrow). A link does not stop "../solvers/x.hpp"
# or "model/../solvers/x.hpp": cmake/check_arrows.cmake (a test) rejects those by text.
#
# lpesim_layer_include_tree(<target> <PUBLIC|PRIVATE> <folder of the source tree>)
function(lpesim_layer_include_tree target scope layer)
  set(tree "${PROJECT_BINARY_DIR}/include/${layer}")
  file(MAKE_DIRECTORY "${tree}")
  file(CREATE_LINK "${PROJECT_SOURCE_DIR}/${layer}" "${tree}/${layer}" SYMBOLIC)
  target_include_directories(${target} ${scope} "$<BUILD_INTERFACE:${tree}>")
endfunction()
