# The arrows by text, the complement of the per-layer include trees (cmake/lpesimLayers.cmake)
# for what a compiler cannot see: an include that climbs out of its folder with "..", and an
# include of a forbidden layer in a file no target compiles. Run as a test:
#   cmake -DLPESIM_SOURCE_DIR=<source tree> -P cmake/check_arrows.cmake
# model/ includes nothing of solvers/ or experiments/; solvers/ nothing of model/ or experiments/.
if(NOT LPESIM_SOURCE_DIR)
  message(FATAL_ERROR "usage: cmake -DLPESIM_SOURCE_DIR=<source tree> -P check_arrows.cmake")
endif()
set(forbidden_model "solvers|experiments|tests")
set(forbidden_solvers "model|experiments|tests")
set(forbidden_experiments "tests")
set(violations "")
foreach(layer model solvers experiments)
  file(GLOB_RECURSE files RELATIVE "${LPESIM_SOURCE_DIR}"
       "${LPESIM_SOURCE_DIR}/${layer}/*.hpp" "${LPESIM_SOURCE_DIR}/${layer}/*.h"
       "${LPESIM_SOURCE_DIR}/${layer}/*.cpp")
  foreach(f IN LISTS files)
    file(STRINGS "${LPESIM_SOURCE_DIR}/${f}" includes REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<]")
    foreach(line IN LISTS includes)
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*[\"<]([^\">]*)[\">].*" "\\1" header "${line}")
      if(header MATCHES "(^|/)\\.\\.(/|$)")
        string(APPEND violations "  ${f}: #include \"${header}\" climbs out of its folder\n")
      elseif(header MATCHES "^(${forbidden_${layer}})/")
        string(APPEND violations "  ${f}: #include \"${header}\": ${layer}/ must not include ${CMAKE_MATCH_1}/\n")
      endif()
    endforeach()
  endforeach()
endforeach()
if(violations)
  message(FATAL_ERROR "check_arrows: includes against the arrows:\n${violations}")
endif()
message(STATUS "check_arrows: model/, solvers/ and experiments/ keep the arrows")
