# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
find_package(benchmark REQUIRED)
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${benches})
  get_filename_component(name ${src} NAME_WE)
  timeslice_add_executable(${name} SRCS ${src}
    LINK_LIBS timeslice_core timeslice_effects timeslice_capture benchmark::benchmark CLI11::CLI11)
endforeach()
