# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
find_package(GTest REQUIRED)

# Real footage lives outside the repository; tests find it through
# TIMESLICE_DATA and skip, saying so, when it is absent.
if(DEFINED ENV{TIMESLICE_DATA})
  set(TS_TEST_DATA_DIR "$ENV{TIMESLICE_DATA}" CACHE PATH "Folder with the evaluation data sets")
else()
  set(TS_TEST_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder with the evaluation data sets")
endif()

add_library(timeslice_test_support INTERFACE)
target_include_directories(timeslice_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)

foreach(module core effects app capture)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
  foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    string(REGEX REPLACE "_test$" "" name ${name})
    timeslice_add_test(${module} ${name} ${src}
      LINK_LIBS timeslice_core timeslice_effects timeslice_capture timeslice_test_support)
  endforeach()
endforeach()

# The bad-input corpus driven through the CLI (tests/data/bad_input); the
# huge PNG it makes at run time is deflated with zlib.
find_package(ZLIB REQUIRED)
target_compile_definitions(test_app_bad_input PRIVATE
  TS_BAD_INPUT_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/bad_input")
target_link_libraries(test_app_bad_input PRIVATE ZLIB::ZLIB)

# The fuzz targets: replayed over their seed corpora by ctest (label fuzz),
# or built for libFuzzer with TS_FUZZ=ON.
add_subdirectory(fuzz)

# timeslice-studio's tests (Qt 6), only where the studio is built. They run
# under Qt's offscreen platform; the one labelled "gui" starts its own X
# server (xvfb-run) and skips, saying so, where none can be started.
if(TARGET timeslice_studio)
  find_package(Qt6 REQUIRED COMPONENTS Widgets Test)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/studio/*_test.cpp)
  foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    string(REGEX REPLACE "_test$" "" name ${name})
    set(labels "")
    if(name STREQUAL "gui")
      set(labels gui)
    endif()
    timeslice_add_test(studio ${name} ${src}
      LINK_LIBS timeslice_studio timeslice_core timeslice_capture timeslice_test_support Qt6::Test
      LABELS ${labels})
    set_property(TEST studio/${name} APPEND PROPERTY ENVIRONMENT
      "QT_QPA_PLATFORM=offscreen;XDG_CONFIG_HOME=${CMAKE_CURRENT_BINARY_DIR}/studio-settings"
      "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/studio/lsan.supp")
  endforeach()
  # Aravis' fake GigE camera listens on 127.0.0.1's GVCP port: one at a time.
  if(TEST studio/fake_camera AND TEST capture/aravis)
    set_tests_properties(studio/fake_camera capture/aravis PROPERTIES RESOURCE_LOCK arv-fake-gv-camera)
  endif()
endif()

# Mesa (llvmpipe) leaks a little at exit, which LeakSanitizer would report,
# and its threads at exit now and then crash LeakSanitizer's tracer under
# load ("Tracer caught signal 11", google/sanitizers#1353): the suites that
# create GL contexts (themselves, or through the timeslice commands they
# run) run without leak detection.
set_property(TEST effects/gl_renderer app/cli app/view app/lattice app/demo app/render
  app/render_audio APPEND PROPERTY
  ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")

# A shader file missing at build time stops the embedding step with its name.
add_test(NAME effects/missing_shader
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/missing_shader.cpp
          -DSHADERS=${PROJECT_SOURCE_DIR}/shaders/no_such_shader.frag
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake)
set_tests_properties(effects/missing_shader PROPERTIES
  PASS_REGULAR_EXPRESSION "no_such_shader\\.frag[ \n]+is[ \n]+missing"
  LABELS effects)

# Tests that need a real device carry the label "hardware" (they skip without one).
set_tests_properties(capture/v4l2_hardware capture/libcamera_hardware PROPERTIES LABELS "capture;hardware")

# The mesh builder is internal to the effects library.
target_include_directories(test_effects_gl_mesh PRIVATE ${PROJECT_SOURCE_DIR}/effects/src)
