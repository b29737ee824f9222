# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
file(GLOB TS_EFFECTS_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# The GL renderer's shaders are embedded into the library; a missing file is
# reported here, at configure time, and again by the build step.
set(TS_SHADERS fullscreen.vert mesh.vert mesh.frag compose.frag
               feather.frag)
set(shader_paths "")
foreach(name IN LISTS TS_SHADERS)
  set(path ${PROJECT_SOURCE_DIR}/shaders/${name})
  if(NOT EXISTS ${path})
    message(FATAL_ERROR "shader source ${path} is missing: the GL renderer cannot be built without it")
  endif()
  list(APPEND shader_paths ${path})
endforeach()
set(embedded ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp)
add_custom_command(
  OUTPUT ${embedded}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${embedded} "-DSHADERS=${shader_paths}"
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake
  DEPENDS ${shader_paths} ${PROJECT_SOURCE_DIR}/cmake/EmbedShaders.cmake
  COMMENT "Embedding GLSL shaders"
  VERBATIM)

# The clip writers: image sequences through OpenImageIO; MP4, MOV and MKV
# through FFmpeg, refused with a clear error in a build without it.
set(TS_EFFECTS_PRIVATE_LIBS OpenGL::OpenGL OpenGL::EGL OpenImageIO::OpenImageIO
  timeslice_core_internal)
if(TS_HAVE_FFMPEG)
  list(APPEND TS_EFFECTS_PRIVATE_LIBS PkgConfig::TS_FFMPEG)
endif()
timeslice_add_library(timeslice_effects
  SRCS ${TS_EFFECTS_SRCS} ${embedded}
  PUBLIC_LINK_LIBS timeslice_core timeslice_opencv
  PRIVATE_LINK_LIBS ${TS_EFFECTS_PRIVATE_LIBS})
target_compile_definitions(timeslice_effects PRIVATE GL_GLEXT_PROTOTYPES=1)
if(TS_HAVE_FFMPEG)
  target_compile_definitions(timeslice_effects PRIVATE TS_HAVE_FFMPEG=1)
endif()
message(STATUS "Clip writers (effects): image sequences; MP4, MOV, MKV: ${TS_HAVE_FFMPEG}")
target_link_libraries(timeslice_effects PRIVATE nlohmann_json::nlohmann_json)
