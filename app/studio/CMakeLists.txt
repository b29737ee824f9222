# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# timeslice-studio: the rig manager, take browser and take viewer (Qt 6
# Widgets). Optional: without Qt 6 the rest of Timeslice builds as before.
option(TS_ENABLE_STUDIO "Build timeslice-studio (Qt 6 Widgets)" ON)
if(TS_ENABLE_STUDIO)
  find_package(Qt6 6.2 QUIET COMPONENTS Widgets Concurrent Test)
endif()
if(NOT TS_ENABLE_STUDIO OR NOT Qt6_FOUND)
  if(Qt6_FOUND)
    set(ts_qt6 "yes")
  else()
    set(ts_qt6 "no")
  endif()
  message(STATUS "timeslice-studio: disabled (TS_ENABLE_STUDIO=${TS_ENABLE_STUDIO}, Qt 6 Widgets found: ${ts_qt6}; "
                 "install qt6-base-dev, see scripts/setup.sh)")
  return()
endif()
message(STATUS "timeslice-studio: enabled (Qt ${Qt6_VERSION})")

file(GLOB TS_STUDIO_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER TS_STUDIO_SRCS EXCLUDE REGEX "/main\\.cpp$")
file(GLOB TS_STUDIO_HDRS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
# The pages and models, shared by the program and its tests.
add_library(timeslice_studio STATIC ${TS_STUDIO_SRCS} ${TS_STUDIO_HDRS})
set_target_properties(timeslice_studio PROPERTIES AUTOMOC ON)
target_include_directories(timeslice_studio PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(timeslice_studio PUBLIC timeslice_core timeslice_capture Qt6::Widgets
                                              Qt6::Concurrent Threads::Threads)
timeslice_apply_flags(timeslice_studio)

timeslice_add_executable(timeslice-studio
  SRCS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp
  LINK_LIBS timeslice_studio)
# Beside the timeslice binary (tests find both through TIMESLICE_BIN).
set_target_properties(timeslice-studio PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/..)
