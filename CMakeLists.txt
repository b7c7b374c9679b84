cmake_minimum_required(VERSION 3.25)
project(circlecal VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CIRCLECAL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CIRCLECAL_BUILD_BENCH "Build the benchmarks" ON)
option(CIRCLECAL_BUILD_APP "Build the calib_circles command" ON)
option(CIRCLECAL_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer (scripts/sanitize.sh)" OFF)
option(CIRCLECAL_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only; scripts/fuzz.sh)" OFF)
if(CIRCLECAL_SANITIZE)
  # Any finding aborts the process, so ctest fails on it.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
  # Under -fsanitize=address Eigen switches to its own aligned malloc/free, while the
  # uninstrumented Ceres keeps glibc's: Eigen templates instantiated on both sides then
  # free with the other's allocator (ASan: "attempting free on address which was not
  # malloc()-ed" in ceres::CovarianceImpl). Keep Eigen's allocator as in the libraries.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(CIRCLECAL_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_library(MRCAL_LIBRARY mrcal REQUIRED)
find_path(MRCAL_INCLUDE_DIR mrcal/mrcal.h REQUIRED)

set(CIRCLECAL_WARNINGS -Wall -Wextra)

add_subdirectory(lib)
if(CIRCLECAL_BUILD_APP)
  add_subdirectory(app)
endif()
if(CIRCLECAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(CIRCLECAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CIRCLECAL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
