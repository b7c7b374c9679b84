#pragma once
// Every public header of circlecal, for a program that wants the whole library in one
// include: #include <circlecal/circlecal.hpp>. Each header also stands on its own.
// tests/public_headers_test.cpp checks that this list names every header here.

#include <circlecal/atomic_file.hpp>
#include <circlecal/batch.hpp>
#include <circlecal/calib_io.hpp>
#include <circlecal/calib_plots.hpp>
#include <circlecal/calibrate.hpp>
#include <circlecal/camera.hpp>
#include <circlecal/camera_file.hpp>
#include <circlecal/camera_models.hpp>
#include <circlecal/circle_image.hpp>
#include <circlecal/config.hpp>
#include <circlecal/detections_io.hpp>
#include <circlecal/dots.hpp>
#include <circlecal/error.hpp>
#include <circlecal/grid.hpp>
#include <circlecal/grid_detect.hpp>
#include <circlecal/image.hpp>
#include <circlecal/image_io.hpp>
#include <circlecal/locate.hpp>
#include <circlecal/overlay.hpp>
#include <circlecal/projection_diff.hpp>
#include <circlecal/report_html.hpp>
#include <circlecal/rig.hpp>
#include <circlecal/rig_io.hpp>
#include <circlecal/synth.hpp>
#include <circlecal/target.hpp>
#include <circlecal/target_formats.hpp>
#include <circlecal/truth.hpp>
#include <circlecal/undistort.hpp>
