# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
cmake_minimum_required(VERSION 3.25)
project(Timeslice VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TS_WERROR "Treat compiler warnings as errors" OFF)
option(TS_ASAN "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TS_TSAN "Build with ThreadSanitizer (not together with TS_ASAN)" OFF)
if(TS_TSAN AND TS_ASAN)
  message(FATAL_ERROR "TS_TSAN and TS_ASAN cannot be combined (one sanitizer runtime per build)")
endif()
option(TS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TS_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(TS_FUZZ "Build the libFuzzer targets of tests/fuzz (implies TS_ASAN)" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(TimesliceHelpers)
include(TimesliceFuzz)

find_package(OpenCV 4.5 REQUIRED COMPONENTS core imgproc imgcodecs video ximgproc calib3d)
find_package(OpenImageIO REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# The GL renderer: libOpenGL (GLVND) for the core-profile entry points, EGL for
# headless contexts (Mesa llvmpipe without a GPU).
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)

find_package(PkgConfig REQUIRED)
# Content addresses of the field cache (XXH3-128 of both images' bytes).
pkg_check_modules(TS_XXHASH REQUIRED IMPORTED_TARGET libxxhash)

# Optional dependencies (the capture backends, the FFV1 frame store, the
# minterpolate peer): TS_ENABLE_<NAME>=AUTO builds with each one that is
# found, ON requires it, OFF leaves it out (cmake/TimesliceHelpers.cmake).
timeslice_optional_dependency(FFMPEG "FFmpeg (file backend, FFV1 frame store)"
  PKG_MODULES libavformat libavcodec libavutil libswscale libswresample)
# The evaluation's minterpolate peer runs libavfilter in-process.
timeslice_optional_dependency(AVFILTER "FFmpeg libavfilter (eval peer minterpolate)"
  REQUIRES TS_HAVE_FFMPEG PKG_MODULES libavfilter)
timeslice_optional_dependency(ARAVIS "Aravis (aravis backend, GigE/USB3 Vision)"
  PKG_MODULES aravis-0.8)
timeslice_optional_dependency(V4L2 "V4L2 (v4l2 backend, Linux kernel headers)"
  HEADER linux/videodev2.h)
timeslice_optional_dependency(LIBCAMERA "libcamera (libcamera backend)"
  PKG_MODULES libcamera)

# OpenCV 4.6's CMake config exports plain include directories; mark them as
# system headers so their -Wdeprecated-enum-enum-conversion warnings under
# C++23 do not defeat TS_WERROR.
add_library(timeslice_opencv INTERFACE)
target_include_directories(timeslice_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(timeslice_opencv INTERFACE ${OpenCV_LIBS})

add_subdirectory(core)
add_subdirectory(effects)
add_subdirectory(capture)
add_subdirectory(app)

if(TS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
