# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# timeslice_add_library(NAME SRCS ... PUBLIC_LINK_LIBS ... PRIVATE_LINK_LIBS ...)
# declares one static library with the project's warning and sanitizer flags,
# its public headers under <folder>/include.

function(timeslice_apply_flags target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
                                           -Wnon-virtual-dtor -Wno-missing-field-initializers)
  if(TS_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(TS_ASAN)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined
                                             -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(TS_TSAN)
    target_compile_options(${target} PRIVATE -fsanitize=thread -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=thread)
  endif()
  if(TS_FUZZ)
    # Coverage for libFuzzer (cmake/TimesliceFuzz.cmake); with GCC every
    # executable links the hook that the instrumentation calls.
    target_compile_options(${target} PRIVATE ${TS_FUZZ_COMPILE_FLAGS})
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "EXECUTABLE" AND TARGET timeslice_fuzz_coverage)
      target_link_libraries(${target} PRIVATE timeslice_fuzz_coverage)
    endif()
  endif()
endfunction()

function(timeslice_add_library name)
  cmake_parse_arguments(ARG "" "" "SRCS;PUBLIC_LINK_LIBS;PRIVATE_LINK_LIBS" ${ARGN})
  add_library(${name} STATIC ${ARG_SRCS})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_LINK_LIBS} PRIVATE ${ARG_PRIVATE_LINK_LIBS})
  timeslice_apply_flags(${name})
endfunction()

function(timeslice_add_executable name)
  cmake_parse_arguments(ARG "" "" "SRCS;LINK_LIBS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  target_link_libraries(${name} PRIVATE ${ARG_LINK_LIBS})
  timeslice_apply_flags(${name})
endfunction()

# timeslice_add_test(MODULE NAME SRC LINK_LIBS ...) builds one GoogleTest
# executable per test file; ctest names it MODULE/NAME.
function(timeslice_add_test module name src)
  cmake_parse_arguments(ARG "" "" "LINK_LIBS;LABELS" ${ARGN})
  set(target test_${module}_${name})
  add_executable(${target} ${src})
  target_link_libraries(${target} PRIVATE ${ARG_LINK_LIBS} GTest::gtest GTest::gtest_main)
  timeslice_apply_flags(${target})
  add_test(NAME ${module}/${name} COMMAND ${target})
  set_tests_properties(${module}/${name} PROPERTIES
    ENVIRONMENT "TIMESLICE_DATA=${TS_TEST_DATA_DIR};TIMESLICE_BIN=$<TARGET_FILE_DIR:timeslice>;TIMESLICE_SOURCE=${PROJECT_SOURCE_DIR}"
    LABELS "${module};${ARG_LABELS}")
endfunction()
