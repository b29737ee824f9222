# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
file(GLOB TS_APP_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
timeslice_add_executable(timeslice
  SRCS ${TS_APP_SRCS}
  LINK_LIBS timeslice_core timeslice_effects timeslice_capture CLI11::CLI11 Threads::Threads)
target_include_directories(timeslice PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
