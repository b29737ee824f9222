// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The GLSL sources of shaders/, embedded into the binary at build time
// (cmake/EmbedShaders.cmake).
#pragma once

#include <string_view>

namespace timeslice::effects {

/// \brief The text of the shader file \p name (e.g. "mesh.vert"), or an
/// empty view if no such shader was embedded.
std::string_view shaderSource(std::string_view name);

} // namespace timeslice::effects
