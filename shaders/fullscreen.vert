// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// One triangle covering the viewport; the per-pixel passes read their inputs
// with texelFetch at ivec2(gl_FragCoord.xy), so no varyings are needed.
#version 330 core

void main()
{
	const vec2 corners[3] = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
	gl_Position = vec4(corners[gl_VertexID], 0.0, 1.0);
}
