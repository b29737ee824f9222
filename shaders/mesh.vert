// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The warped mesh of one layer. The index buffer names vertices of the padded
// (W + 2) x (H + 2) grid: index = vy * (W + 2) + vx, image pixel
// (vx - 1, vy - 1). Ring vertices take their nearest pixel's data (clamp to
// edge).
//
// Each field texel holds (u, v, div, confidence): div is the field's
// divergence at the render's connectedness radius, which is linear, so the
// layer's motion D = sum_k s_k f_k (up to three fields, added in order) has
// div(D) = sum_k s_k div_k; the confidence is that of the layer's image.
// With no field (the only image with a positive weight) D = 0 and the
// confidence comes from its own texture.
//
// Per vertex, as cpu_renderer.cpp: connectedness c = max(clamp(1 - div^2),
// floor) * confidence, depth |D| (faster in front), the position snapped to
// 1/256 pixel; image row y is drawn at window row y + 0.5 (no flip).
#version 330 core

uniform sampler2D field0;
uniform sampler2D field1;
uniform sampler2D field2;
uniform sampler2D confidence;
uniform int termCount;
uniform vec3 scales;
uniform ivec2 size;
uniform float minConnectedness;
uniform bool zeroToOneDepth; // glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE) is active

noperspective out vec2 sourcePoint;
noperspective out float connectedness;
noperspective out vec2 motion;

void main()
{
	int cols = size.x + 2;
	ivec2 grid = ivec2(gl_VertexID % cols, gl_VertexID / cols) - 1;
	ivec2 p = clamp(grid, ivec2(0), size - 1);
	vec4 sum;
	if (termCount == 0) {
		sum = vec4(0.0, 0.0, 0.0, texelFetch(confidence, p, 0).x);
	} else {
		sum = texelFetch(field0, p, 0);
		sum.xyz *= scales.x;
		if (termCount > 1)
			sum.xyz += scales.y * texelFetch(field1, p, 0).xyz;
		if (termCount > 2)
			sum.xyz += scales.z * texelFetch(field2, p, 0).xyz;
	}
	vec2 d = clamp(sum.xy, vec2(-1048576.0), vec2(1048576.0));
	float c = clamp(1.0 - sum.z * sum.z, 0.0, 1.0);
	// (x + D) rounded to 1/256, ties to even: x is an integer, so rounding D
	// alone gives the same bits without the float sum's rounding.
	vec2 position = vec2(grid) + roundEven(d * 256.0) * (1.0 / 256.0);
	// A larger magnitude is nearer; 0 stays above the cleared depth 0.
	// Scaling by a power of two keeps the order exact.
	float z = min(exp2(-20.0) + sqrt(d.x * d.x + d.y * d.y) * exp2(-17.0), 1.0);
	sourcePoint = vec2(grid);
	connectedness = max(c, minConnectedness) * sum.w;
	motion = d;
	gl_Position = vec4((position + 0.5) * (2.0 / vec2(size)) - 1.0,
	                   zeroToOneDepth ? z : 2.0 * z - 1.0, 1.0);
}
