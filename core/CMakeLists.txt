# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
file(GLOB TS_CORE_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(TS_CORE_PRIVATE_LIBS OpenImageIO::OpenImageIO yaml-cpp nlohmann_json::nlohmann_json
  Threads::Threads PkgConfig::TS_XXHASH)
if(TS_HAVE_FFMPEG)
  list(APPEND TS_CORE_PRIVATE_LIBS PkgConfig::TS_FFMPEG)
endif()
# Headers the project's own modules share but its users do not see
# (internal/timeslice/core/internal/: the libav helpers, writing whole buffers).
add_library(timeslice_core_internal INTERFACE)
target_include_directories(timeslice_core_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/internal)
list(APPEND TS_CORE_PRIVATE_LIBS timeslice_core_internal)
timeslice_add_library(timeslice_core
  SRCS ${TS_CORE_SRCS}
  PUBLIC_LINK_LIBS timeslice_opencv
  PRIVATE_LINK_LIBS ${TS_CORE_PRIVATE_LIBS})
# The take's FFV1 frame store (storage "ffv1") is built only with FFmpeg;
# without it that storage is refused with a clear error and raw still works.
if(TS_HAVE_FFMPEG)
  target_compile_definitions(timeslice_core PRIVATE TS_HAVE_FFMPEG=1)
endif()
message(STATUS "FFV1 frame store (core): ${TS_HAVE_FFMPEG}")
