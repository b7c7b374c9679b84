# The circlecal library: one folder per pipeline stage under src/, public headers in
# include/circlecal/. OpenCV, yaml-cpp, mrcal and Ceres stay PRIVATE: the public headers
# only need Eigen and the standard library.
file(GLOB_RECURSE CIRCLECAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(circlecal ${CIRCLECAL_SOURCES})
add_library(circlecal::circlecal ALIAS circlecal)
target_compile_features(circlecal PUBLIC cxx_std_17)
target_compile_options(circlecal PRIVATE ${CIRCLECAL_WARNINGS})
set_target_properties(circlecal PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(circlecal
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:include>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/src
    ${MRCAL_INCLUDE_DIR})
target_link_libraries(circlecal
  PUBLIC Eigen3::Eigen
  PRIVATE ${OpenCV_LIBS} Ceres::ceres yaml-cpp nlohmann_json::nlohmann_json ${MRCAL_LIBRARY})
