# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
file(GLOB TS_EFFECTS_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
timeslice_add_library(timeslice_effects
  SRCS ${TS_EFFECTS_SRCS}
  PUBLIC_LINK_LIBS timeslice_core timeslice_opencv)
