include(GNUInstallDirs)
find_package(CLI11 REQUIRED)
# The pipeline (config -> detection -> calibration -> one all-or-nothing output set, for one
# camera and for rigs) is shared by the CLI and the Python module (python/), so that both
# run the same code: a static library of its own.
add_library(calib_circles_pipeline STATIC pipeline.cpp rig_pipeline.cpp interrupt.cpp progress.cpp)
set_target_properties(calib_circles_pipeline PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(calib_circles_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(calib_circles_pipeline PRIVATE ${CIRCLECAL_WARNINGS})
target_link_libraries(calib_circles_pipeline PUBLIC circlecal::circlecal CLI11::CLI11 nlohmann_json::nlohmann_json)

file(GLOB CALIB_CIRCLES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM CALIB_CIRCLES_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/pipeline.cpp ${CMAKE_CURRENT_SOURCE_DIR}/rig_pipeline.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/interrupt.cpp ${CMAKE_CURRENT_SOURCE_DIR}/progress.cpp)
add_executable(calib_circles ${CALIB_CIRCLES_SOURCES})
target_compile_options(calib_circles PRIVATE ${CIRCLECAL_WARNINGS})
target_link_libraries(calib_circles PRIVATE calib_circles_pipeline)
install(TARGETS calib_circles RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
