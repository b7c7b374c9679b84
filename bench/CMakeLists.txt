# Benchmarks: accuracy and speed targets live here, not in timed unit tests. Each compares
# against an OpenCV peer in the same run and prints ratios.
add_executable(locator_bench locator_bench.cpp plot.cpp)
target_compile_options(locator_bench PRIVATE ${CIRCLECAL_WARNINGS})
target_include_directories(locator_bench PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
target_link_libraries(locator_bench PRIVATE circlecal::circlecal ${OpenCV_LIBS})

add_executable(detect_bench detect_bench.cpp)
target_compile_options(detect_bench PRIVATE ${CIRCLECAL_WARNINGS})
target_compile_definitions(detect_bench PRIVATE CIRCLECAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(detect_bench PRIVATE circlecal::circlecal ${OpenCV_LIBS})

# The bias model against ground truth, the floor and OpenCV (docs/bias_benchmark.md).
add_executable(bias_bench bias_bench.cpp)
target_compile_options(bias_bench PRIVATE ${CIRCLECAL_WARNINGS})
target_link_libraries(bias_bench PRIVATE circlecal::circlecal ${OpenCV_LIBS})

# Calibration speed against cv::calibrateCamera (docs/calib_benchmark.md).
add_executable(calib_bench calib_bench.cpp)
target_compile_options(calib_bench PRIVATE ${CIRCLECAL_WARNINGS})
target_link_libraries(calib_bench PRIVATE circlecal::circlecal ${OpenCV_LIBS})

# Every locator on the real photographs of ../shared (docs/real_benchmark.md).
add_executable(real_bench real_bench.cpp)
target_compile_options(real_bench PRIVATE ${CIRCLECAL_WARNINGS})
target_compile_definitions(real_bench PRIVATE CIRCLECAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(real_bench PRIVATE circlecal::circlecal ${OpenCV_LIBS})

# Every locator and OpenCV under photometric stress, against the truth and the noise floor
# (docs/stress_benchmark.md).
add_executable(stress_bench stress_bench.cpp)
target_compile_options(stress_bench PRIVATE ${CIRCLECAL_WARNINGS})
target_link_libraries(stress_bench PRIVATE circlecal::circlecal ${OpenCV_LIBS})

# The stereo rig calibration against ground truth and cv::stereoCalibrate (docs/rig_benchmark.md).
add_executable(rig_bench rig_bench.cpp)
target_compile_options(rig_bench PRIVATE ${CIRCLECAL_WARNINGS})
target_link_libraries(rig_bench PRIVATE circlecal::circlecal ${OpenCV_LIBS})

# Every locator's centres on a fixed varied set of dots, and the largest change against an
# earlier run's file: speed changes must not move centres (docs/locators.md, issue 13).
add_executable(locator_check locator_check.cpp)
target_compile_options(locator_check PRIVATE ${CIRCLECAL_WARNINGS})
target_link_libraries(locator_check PRIVATE circlecal::circlecal)
