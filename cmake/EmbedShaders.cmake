# SPDX-License-Identifier: Apache-2.0
# Copyright (C) 2026 The Timeslice authors
#
# Build-time step (cmake -P): writes OUTPUT, a C++ source defining
# timeslice::effects::shaderSource(name) over the GLSL files in SHADERS
# (a ';'-separated list of paths). A missing file stops the build with its
# name; the configure step checks the same list first.
if(NOT DEFINED OUTPUT OR NOT DEFINED SHADERS)
  message(FATAL_ERROR "EmbedShaders.cmake: OUTPUT and SHADERS must be set")
endif()
set(body "")
set(table "")
foreach(path IN LISTS SHADERS)
  if(NOT EXISTS "${path}")
    message(FATAL_ERROR "shader source ${path} is missing: the GL renderer cannot be built without it")
  endif()
  file(READ "${path}" text)
  if(text MATCHES "\\)TSGLSL\"")
    message(FATAL_ERROR "shader source ${path} contains the raw-string delimiter )TSGLSL\"")
  endif()
  get_filename_component(name "${path}" NAME)
  string(MAKE_C_IDENTIFIER "${name}" id)
  string(APPEND body "const char k_${id}[] = R\"TSGLSL(${text})TSGLSL\";\n")
  string(APPEND table "\t\t{ \"${name}\", k_${id} },\n")
endforeach()
file(WRITE "${OUTPUT}.tmp"
"// Generated from shaders/ by cmake/EmbedShaders.cmake; do not edit.
#include \"shader_sources.h\"

#include <utility>

namespace timeslice::effects {
namespace {
${body}
} // namespace

std::string_view shaderSource(std::string_view name)
{
	static const std::pair<std::string_view, const char *> sources[] = {
${table}	};
	for (const auto &[key, text] : sources)
		if (key == name)
			return text;
	return {};
}

} // namespace timeslice::effects
")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
