# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
file(GLOB TS_CORE_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
timeslice_add_library(timeslice_core
  SRCS ${TS_CORE_SRCS}
  PUBLIC_LINK_LIBS timeslice_opencv
  PRIVATE_LINK_LIBS OpenImageIO::OpenImageIO yaml-cpp nlohmann_json::nlohmann_json Threads::Threads)
