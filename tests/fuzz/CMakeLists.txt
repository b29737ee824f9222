# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# One fuzz target per reader of outside input: tests/fuzz/<target>_fuzz.cpp
# with its seed corpus in tests/fuzz/corpus/<target>/. With TS_FUZZ=ON each
# is a libFuzzer program fuzz_<target> (run them with scripts/fuzz.sh);
# otherwise each is a replay program. Either way ctest's fuzz/replay_<target>
# (label fuzz) feeds it every file of its corpus once.
set(TS_FUZZ_TARGETS rig manifest journal ffv1 flo exr constraints image shot field_cache alignment)

foreach(name ${TS_FUZZ_TARGETS})
  set(target fuzz_${name})
  add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cpp)
  # Each links only the library it fuzzes, so it builds as soon as that one has.
  if(name STREQUAL "rig")
    target_link_libraries(${target} PRIVATE timeslice_capture timeslice_core)
  elseif(name STREQUAL "shot")
    target_link_libraries(${target} PRIVATE timeslice_effects timeslice_core)
  else()
    target_link_libraries(${target} PRIVATE timeslice_core)
  endif()
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  timeslice_apply_flags(${target})
  if(TS_FUZZ)
    if(TS_FUZZ_MODE STREQUAL "gcc")
      add_dependencies(${target} timeslice_fuzzer_archive)
      target_link_libraries(${target} PRIVATE ${TS_FUZZ_ARCHIVE})
    else()
      target_link_options(${target} PRIVATE ${TS_FUZZ_LINK_FLAGS})
    endif()
    # libFuzzer runs every seed once and stops.
    add_test(NAME fuzz/replay_${name}
      COMMAND ${target} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz/replay_${name} PROPERTIES LABELS fuzz)
  else()
    target_sources(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
    add_test(NAME fuzz/replay_${name}
      COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz/replay_${name} PROPERTIES LABELS fuzz)
  endif()
endforeach()
# Three targets call OpenImageIO themselves (tests/fuzz/image_header.h).
target_link_libraries(fuzz_exr PRIVATE OpenImageIO::OpenImageIO)
target_link_libraries(fuzz_image PRIVATE OpenImageIO::OpenImageIO)
target_link_libraries(fuzz_field_cache PRIVATE OpenImageIO::OpenImageIO)
# The FFV1 decoder is internal to the core library.
target_include_directories(fuzz_ffv1 PRIVATE ${PROJECT_SOURCE_DIR}/core/src)
