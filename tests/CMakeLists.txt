find_package(GTest REQUIRED)
include(GoogleTest)
# Tests read the shared real photographs from ../shared beside the project root.
get_filename_component(CIRCLECAL_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
# CIRCLECAL_TEST_GLOB narrows the suite while developing one unit (e.g. moments_test.cpp).
set(CIRCLECAL_TEST_GLOB "*_test.cpp" CACHE STRING "Test sources to build")
set(CIRCLECAL_TEST_PATTERNS "")
foreach(pattern IN LISTS CIRCLECAL_TEST_GLOB)
  list(APPEND CIRCLECAL_TEST_PATTERNS ${CMAKE_CURRENT_SOURCE_DIR}/${pattern})
endforeach()
file(GLOB CIRCLECAL_TEST_SOURCES CONFIGURE_DEPENDS ${CIRCLECAL_TEST_PATTERNS})
add_executable(circlecal_tests ${CIRCLECAL_TEST_SOURCES})
# The CLI's progress bar (app/progress.cpp) is tested as a unit.
target_sources(circlecal_tests PRIVATE ${PROJECT_SOURCE_DIR}/app/progress.cpp)
target_compile_options(circlecal_tests PRIVATE ${CIRCLECAL_WARNINGS})
target_include_directories(circlecal_tests PRIVATE ${PROJECT_SOURCE_DIR}/lib/src ${PROJECT_SOURCE_DIR}/app ${MRCAL_INCLUDE_DIR})
target_compile_definitions(circlecal_tests PRIVATE
  CIRCLECAL_SHARED_DIR="${CIRCLECAL_SHARED_DIR}"
  CIRCLECAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CIRCLECAL_APP="$<TARGET_FILE:calib_circles>")
target_link_libraries(circlecal_tests PRIVATE circlecal::circlecal ${OpenCV_LIBS} ${MRCAL_LIBRARY}
  nlohmann_json::nlohmann_json yaml-cpp GTest::gtest_main)
add_dependencies(circlecal_tests calib_circles)
gtest_discover_tests(circlecal_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)

# The installed package, used by a project outside the tree: install into a temporary
# prefix, then find_package(circlecal) + build + run tests/consumer (tests/consumer/run.sh).
add_test(NAME consumer_find_package COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR})
set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 120)

# Our calibration against mrcal's on the demo set (scripts/mrcal_crosscheck.sh), where mrcal is installed.
find_program(MRCAL_CALIBRATE_CAMERAS mrcal-calibrate-cameras)
if(MRCAL_CALIBRATE_CAMERAS AND CIRCLECAL_BUILD_APP)
  add_test(NAME mrcal_crosscheck COMMAND ${PROJECT_SOURCE_DIR}/scripts/mrcal_crosscheck.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(mrcal_crosscheck PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77)
endif()

# A rig's .cameramodel files in mrcal-stereo (scripts/rig_mrcal_stereo_check.sh), where mrcal is installed.
find_program(MRCAL_STEREO mrcal-stereo)
if(MRCAL_STEREO AND CIRCLECAL_BUILD_APP)
  add_test(NAME rig_mrcal_stereo COMMAND ${PROJECT_SOURCE_DIR}/scripts/rig_mrcal_stereo_check.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(rig_mrcal_stereo PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()

# report.html in a real browser (headless Chromium), where it is installed.
if(CIRCLECAL_BUILD_APP)
  add_test(NAME report_html_browser COMMAND ${PROJECT_SOURCE_DIR}/scripts/report_html_check.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(report_html_browser PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()

# Our projection uncertainty against mrcal.projection_uncertainty on the same points.
if(MRCAL_CALIBRATE_CAMERAS AND CIRCLECAL_BUILD_APP)
  add_test(NAME mrcal_uncertainty COMMAND ${PROJECT_SOURCE_DIR}/scripts/mrcal_uncertainty_check.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(mrcal_uncertainty PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()
