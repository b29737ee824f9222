// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The warped mesh of one layer. The index buffer names vertices of the padded
// (W + 2) x (H + 2) grid: index = vy * (W + 2) + vx, image pixel
// (vx - 1, vy - 1). Ring vertices take their nearest pixel's data (clamp to
// edge). The layer's motion is D = sum_k s_k f_k over up to three fields,
// added in order. Positions are snapped to 1/256 pixel as in
// cpu_renderer.cpp; image row y is drawn at window row y + 0.5 (no flip).
// Only the source point is interpolated: mesh.frag derives the rest from it.
#version 330 core

uniform sampler2D field0;
uniform sampler2D field1;
uniform sampler2D field2;
uniform int termCount;
uniform vec3 scales;
uniform ivec2 size;

noperspective out vec2 sourcePoint;

void main()
{
	int cols = size.x + 2;
	ivec2 grid = ivec2(gl_VertexID % cols, gl_VertexID / cols) - 1;
	ivec2 p = clamp(grid, ivec2(0), size - 1);
	vec2 d = vec2(0.0);
	if (termCount > 0)
		d = scales.x * texelFetch(field0, p, 0).xy;
	if (termCount > 1)
		d += scales.y * texelFetch(field1, p, 0).xy;
	if (termCount > 2)
		d += scales.z * texelFetch(field2, p, 0).xy;
	d = clamp(d, vec2(-1048576.0), vec2(1048576.0));
	// (x + D) rounded to 1/256, ties to even: x is an integer, so rounding D
	// alone gives the same bits without the float sum's rounding.
	vec2 position = vec2(grid) + roundEven(d * 256.0) * (1.0 / 256.0);
	sourcePoint = vec2(grid);
	gl_Position = vec4((position + 0.5) * (2.0 / vec2(size)) - 1.0, 0.0, 1.0);
}
