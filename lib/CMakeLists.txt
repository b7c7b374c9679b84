# The circlecal library: one folder per pipeline stage under src/, public headers in
# include/circlecal/. OpenCV, yaml-cpp, libjpeg, mrcal, Ceres and cairo stay PRIVATE: the
# public headers only need Eigen and the standard library.
find_package(PkgConfig REQUIRED)
# cairo draws the printable targets (target.hpp). Linked by full path (as mrcal), so the
# installed package needs no pkg-config module of its own.
pkg_check_modules(CAIRO REQUIRED cairo)
# libdeflate inflates greyscale PNGs (io/png_decode.cpp, about twice zlib's speed) and
# computes the PNG chunks' CRCs; linked by full path too.
pkg_check_modules(DEFLATE REQUIRED libdeflate)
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
    ${MRCAL_INCLUDE_DIR}
    ${CAIRO_INCLUDE_DIRS}
    ${DEFLATE_INCLUDE_DIRS})
# OpenCV's imgcodecs is not linked but opened on first use (io/codecs.hpp): on Debian it
# brings GDAL and ~120 more libraries whose loading was most of every process's start-up.
# Its headers come with OpenCV's include directory; the path found here is opened first.
get_target_property(CIRCLECAL_IMGCODECS_LIBRARY opencv_imgcodecs IMPORTED_LOCATION_RELEASE)
if(NOT CIRCLECAL_IMGCODECS_LIBRARY)
  get_target_property(CIRCLECAL_IMGCODECS_LIBRARY opencv_imgcodecs LOCATION)
endif()
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/io/codecs.cpp APPEND PROPERTY
  COMPILE_DEFINITIONS CIRCLECAL_IMGCODECS_LIBRARY="${CIRCLECAL_IMGCODECS_LIBRARY}")
set(CIRCLECAL_OPENCV_LINKED ${OpenCV_LIBS})  # the components found at the top, imgcodecs aside
list(REMOVE_ITEM CIRCLECAL_OPENCV_LINKED opencv_imgcodecs)
target_link_libraries(circlecal
  PUBLIC Eigen3::Eigen
  PRIVATE ${CIRCLECAL_OPENCV_LINKED} ${CMAKE_DL_LIBS} Ceres::ceres yaml-cpp nlohmann_json::nlohmann_json JPEG::JPEG
    ${MRCAL_LIBRARY} ${CAIRO_LINK_LIBRARIES} ${DEFLATE_LINK_LIBRARIES})

# Install: headers, the library and a CMake package, so that another project's
# find_package(circlecal) + target_link_libraries(x circlecal::circlecal) works.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(circlecal PROPERTIES EXPORT_NAME circlecal)
install(TARGETS circlecal EXPORT circlecalTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/circlecal DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT circlecalTargets NAMESPACE circlecal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/circlecal)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/circlecalConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/circlecalConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/circlecal)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/circlecalConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/circlecalConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/circlecalConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/circlecal)
