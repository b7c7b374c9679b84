# The `circlecal` Python module (pybind11), built into build/python/ so that
# PYTHONPATH=build/python python3 -c "import circlecal" works after scripts/build.sh.
pybind11_add_module(circlecal_python MODULE circlecal_module.cpp)
set_target_properties(circlecal_python PROPERTIES
  OUTPUT_NAME circlecal
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_compile_options(circlecal_python PRIVATE ${CIRCLECAL_WARNINGS})
target_compile_definitions(circlecal_python PRIVATE CIRCLECAL_VERSION="${PROJECT_VERSION}")
target_link_libraries(circlecal_python PRIVATE calib_circles_pipeline)

if(CIRCLECAL_BUILD_TESTS)
  # pytest under ctest; exit 77 (skipped) when pytest or NumPy is not installed.
  get_filename_component(CIRCLECAL_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
  add_test(NAME python_pytest
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/python
            CIRCLECAL_SOURCE_DIR=${PROJECT_SOURCE_DIR} CIRCLECAL_SHARED_DIR=${CIRCLECAL_SHARED_DIR}
            sh -c "\"$0\" -c 'import pytest, numpy' 2>/dev/null || exit 77; exec \"$0\" -m pytest \"$1\" -q -p no:cacheprovider"
            ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_pytest PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()
