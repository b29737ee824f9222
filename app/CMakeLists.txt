# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
file(GLOB TS_APP_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER TS_APP_SRCS EXCLUDE REGEX "/view_main\\.cpp$")
if(NOT TS_HAVE_AVFILTER)
  list(FILTER TS_APP_SRCS EXCLUDE REGEX "/minterpolate_peer\\.cpp$")
endif()
timeslice_add_executable(timeslice
  SRCS ${TS_APP_SRCS}
  LINK_LIBS timeslice_core timeslice_effects timeslice_capture CLI11::CLI11 Threads::Threads)
target_include_directories(timeslice PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The evaluation's DeepFlow and TV-L1 peers (OpenCV contrib's optflow): only
# this program links it.
find_package(OpenCV 4.5 REQUIRED COMPONENTS optflow)
target_link_libraries(timeslice PRIVATE opencv_optflow)
# take export muxes FFV1 packets into Matroska through libavformat.
if(TS_HAVE_FFMPEG)
  target_link_libraries(timeslice PRIVATE PkgConfig::TS_FFMPEG timeslice_core_internal)
  target_compile_definitions(timeslice PRIVATE TS_HAVE_FFMPEG=1)
endif()
if(TS_HAVE_AVFILTER)
  target_link_libraries(timeslice PRIVATE PkgConfig::TS_AVFILTER)
  target_compile_definitions(timeslice PRIVATE TS_HAVE_AVFILTER=1)
endif()

# timeslice-view: the real-time GLFW viewer (needs an X server; tests run it
# under xvfb-run).
option(TS_ENABLE_VIEWER "Build timeslice-view (GLFW)" ON)
find_package(glfw3 3.3 QUIET)
if(TS_ENABLE_VIEWER AND glfw3_FOUND)
  message(STATUS "timeslice-view: enabled (GLFW ${glfw3_VERSION})")
  timeslice_add_executable(timeslice-view
    SRCS ${CMAKE_CURRENT_SOURCE_DIR}/src/view_main.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/cli_common.cpp
         ${CMAKE_CURRENT_SOURCE_DIR}/src/take_lattice.cpp
    LINK_LIBS timeslice_core timeslice_effects CLI11::CLI11 Threads::Threads glfw OpenGL::OpenGL)
  target_include_directories(timeslice-view PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_compile_definitions(timeslice-view PRIVATE GL_GLEXT_PROTOTYPES=1 GLFW_INCLUDE_NONE)
else()
  message(STATUS "timeslice-view: disabled (TS_ENABLE_VIEWER=${TS_ENABLE_VIEWER}, GLFW 3.3 found: ${glfw3_FOUND})")
endif()

# timeslice-studio: the Qt 6 rig manager and take browser (app/studio/).
add_subdirectory(studio)
