# libFuzzer targets (LPESIM_FUZZ=ON, clang only): the engine-file parser and the combustion-table
# parser. scripts/ci_extra.sh builds them with clang and runs each for a bounded time on the seed
# corpus in fuzz/corpus/{engine,table}/.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "LPESIM_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
set(LPESIM_FUZZ_SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
# The parsers under test are instrumented for coverage (fuzzer-no-link), the targets get the driver.
target_compile_options(lpesim_model PRIVATE -fsanitize=fuzzer-no-link ${LPESIM_FUZZ_SAN})
set(LPESIM_FUZZ_FLAGS -fsanitize=fuzzer ${LPESIM_FUZZ_SAN})
foreach(target engine_input_fuzz combustion_table_fuzz)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE lpesim::model)
  target_compile_options(${target} PRIVATE ${LPESIM_FUZZ_FLAGS})
  target_link_options(${target} PRIVATE ${LPESIM_FUZZ_FLAGS})
  target_compile_definitions(${target} PRIVATE LPESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
