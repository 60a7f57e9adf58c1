# The arrows, proved by the compiler: a source that links one layer and includes a header of a
# layer it must not see is built (EXCLUDE_FROM_ALL, by the test) and must stop with that header
# "not found" (cmake/lpesimLayers.cmake). One test per forbidden arrow:
#   <test name> <layer target it links> <allowed header> <forbidden header>
set(LPESIM_ARROWS
  "model_sees_solvers      lpesim::model   model/engine_model.hpp solvers/registry.hpp"
  "model_sees_experiments  lpesim::model   model/engine_model.hpp experiments/run.hpp"
  "solvers_see_model       lpesim::solvers solvers/registry.hpp   model/engine_model.hpp"
  "solvers_see_experiments lpesim::solvers solvers/registry.hpp   experiments/run.hpp")
foreach(arrow IN LISTS LPESIM_ARROWS)
  string(REGEX REPLACE " +" ";" arrow "${arrow}")
  list(GET arrow 0 name)
  list(GET arrow 1 layer)
  list(GET arrow 2 allowed)
  list(GET arrow 3 forbidden)
  # A probe of a header that is gone would pass for the wrong reason.
  foreach(h ${allowed} ${forbidden})
    if(NOT EXISTS "${PROJECT_SOURCE_DIR}/${h}")
      message(FATAL_ERROR "tests/arrows: ${h} no longer exists: name another header of its layer")
    endif()
  endforeach()
  add_library(lpesim_arrow_${name} OBJECT EXCLUDE_FROM_ALL probe.cpp)
  target_link_libraries(lpesim_arrow_${name} PRIVATE ${layer})
  target_compile_definitions(lpesim_arrow_${name} PRIVATE
    LPESIM_ARROW_ALLOWED="${allowed}" LPESIM_ARROW_FORBIDDEN="${forbidden}")
  add_test(NAME Arrows.${name}
           COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --config $<CONFIG> --target lpesim_arrow_${name})
  string(REPLACE "." "\\." forbidden_re "${forbidden}")
  # GCC: "x.hpp: No such file or directory"; clang: "'x.hpp' file not found".
  set_tests_properties(Arrows.${name} PROPERTIES
    PASS_REGULAR_EXPRESSION "${forbidden_re}'?:? (No such file or directory|file not found)"
    RESOURCE_LOCK lpesim_build_tree TIMEOUT 300)
endforeach()
