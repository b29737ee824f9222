# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# timeslice_add_library(NAME SRCS ... PUBLIC_LINK_LIBS ... PRIVATE_LINK_LIBS ...)
# declares one static library with the project's warning and sanitizer flags,
# its public headers under <folder>/include.
#
# timeslice_optional_dependency(NAME DOC [REQUIRES VAR] PKG_MODULES ... | HEADER H)
# looks for one optional dependency, found through pkg-config (the imported
# target PkgConfig::TS_<NAME>) or as a C++ header, and sets TS_HAVE_<NAME>.
# The cache option TS_ENABLE_<NAME> is AUTO (use it where found), ON (stop
# with an error where it is not) or OFF; REQUIRES names a TS_HAVE_ variable
# without which it is not looked for.

function(timeslice_optional_dependency name doc)
  cmake_parse_arguments(ARG "" "HEADER;REQUIRES" "PKG_MODULES" ${ARGN})
  set(TS_ENABLE_${name} AUTO CACHE STRING "${doc} (AUTO, ON, OFF)")
  set_property(CACHE TS_ENABLE_${name} PROPERTY STRINGS AUTO ON OFF)
  if(NOT TS_ENABLE_${name} MATCHES "^(AUTO|ON|OFF)$")
    message(FATAL_ERROR "TS_ENABLE_${name}=${TS_ENABLE_${name}}: must be AUTO, ON or OFF")
  endif()
  set(found FALSE)
  set(wanted TRUE)
  if(TS_ENABLE_${name} STREQUAL "OFF" OR (ARG_REQUIRES AND NOT ${ARG_REQUIRES}))
    set(wanted FALSE)
  endif()
  if(wanted)
    if(ARG_PKG_MODULES)
      pkg_check_modules(TS_${name} IMPORTED_TARGET GLOBAL ${ARG_PKG_MODULES})
      set(found ${TS_${name}_FOUND})
    else()
      include(CheckIncludeFileCXX)
      check_include_file_cxx(${ARG_HEADER} TS_${name}_HEADER)
      set(found ${TS_${name}_HEADER})
    endif()
  endif()
  if(TS_ENABLE_${name} STREQUAL "ON" AND NOT found)
    if(ARG_REQUIRES AND NOT ${ARG_REQUIRES})
      message(FATAL_ERROR "TS_ENABLE_${name}=ON needs ${ARG_REQUIRES}, which is false")
    endif()
    message(FATAL_ERROR "TS_ENABLE_${name}=ON but ${ARG_PKG_MODULES}${ARG_HEADER} was not found")
  endif()
  if(found)
    set(found TRUE)
  else()
    set(found FALSE)
  endif()
  message(STATUS "${doc}: ${found}")
  set(TS_HAVE_${name} ${found} PARENT_SCOPE)
endfunction()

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
