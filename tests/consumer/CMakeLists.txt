# A project outside the tree that uses the installed library, as a user would:
#   cmake -S tests/consumer -B build_consumer -DCMAKE_PREFIX_PATH=<install prefix>
cmake_minimum_required(VERSION 3.25)
project(circlecal_consumer LANGUAGES CXX)
find_package(circlecal REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE circlecal::circlecal)
