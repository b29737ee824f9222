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
option(TS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TS_BUILD_BENCH "Build the Google Benchmark programs" ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(TimesliceHelpers)

find_package(OpenCV 4.5 REQUIRED COMPONENTS core imgproc imgcodecs video ximgproc calib3d)
find_package(OpenImageIO REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

# Capture backends: AUTO builds each one whose library is found; ON requires it.
set(TS_ENABLE_FFMPEG AUTO CACHE STRING "file capture backend through FFmpeg (AUTO, ON, OFF)")
if(NOT TS_ENABLE_FFMPEG STREQUAL "OFF")
  pkg_check_modules(TS_FFMPEG IMPORTED_TARGET libavformat libavcodec libavutil libswscale libswresample)
endif()
set(TS_HAVE_FFMPEG ${TS_FFMPEG_FOUND})
if(TS_ENABLE_FFMPEG STREQUAL "ON" AND NOT TS_HAVE_FFMPEG)
  message(FATAL_ERROR "TS_ENABLE_FFMPEG=ON but FFmpeg's libraries were not found")
endif()
message(STATUS "FFmpeg (file backend): ${TS_HAVE_FFMPEG}")
set(TS_ENABLE_ARAVIS AUTO CACHE STRING "aravis capture backend, GigE/USB3 Vision (AUTO, ON, OFF)")
if(NOT TS_ENABLE_ARAVIS STREQUAL "OFF")
  pkg_check_modules(TS_ARAVIS IMPORTED_TARGET aravis-0.8)
endif()
set(TS_HAVE_ARAVIS ${TS_ARAVIS_FOUND})
if(TS_ENABLE_ARAVIS STREQUAL "ON" AND NOT TS_HAVE_ARAVIS)
  message(FATAL_ERROR "TS_ENABLE_ARAVIS=ON but aravis-0.8 was not found")
endif()
message(STATUS "Aravis (aravis backend): ${TS_HAVE_ARAVIS}")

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
