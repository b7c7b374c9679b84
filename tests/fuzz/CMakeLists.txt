# libFuzzer targets (scripts/fuzz.sh). Only with clang: the top level adds
# -fsanitize=fuzzer-no-link,address,undefined to everything when CIRCLECAL_FUZZ is ON, so
# the library is coverage-instrumented too.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CIRCLECAL_FUZZ needs clang (CC=clang CXX=clang++): libFuzzer is part of clang")
endif()
foreach(target fuzz_image fuzz_config)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE ${CIRCLECAL_WARNINGS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE circlecal::circlecal)
endforeach()
