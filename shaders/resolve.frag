// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Normalises the blend (eq. 5.5), falls back to the un-warped blend
// sum_i w_i I_i(p) where no layer counts, applies the 3x3 binomial low-pass
// where a feathering mark lies in the 3x3 neighbourhood, and rounds to
// 8 bits (ties to even).
#version 330 core

uniform sampler2D blend;
uniform sampler2D marks;
uniform usampler2D image0;
uniform usampler2D image1;
uniform usampler2D image2;
uniform usampler2D image3;
uniform vec4 weights; // 0 for absent images
uniform bool feather;

layout(location = 0) out vec4 result;

vec3 resolved(ivec2 q)
{
	vec4 b = texelFetch(blend, q, 0);
	if (b.a > 0.0)
		return b.rgb * (1.0 / b.a);
	// Layer order, as the CPU reference adds them.
	vec3 fallback = weights.x * vec3(texelFetch(image0, q, 0).rgb);
	fallback += weights.y * vec3(texelFetch(image1, q, 0).rgb);
	if (weights.z > 0.0)
		fallback += weights.z * vec3(texelFetch(image2, q, 0).rgb);
	if (weights.w > 0.0)
		fallback += weights.w * vec3(texelFetch(image3, q, 0).rgb);
	return fallback;
}

void main()
{
	ivec2 size = textureSize(blend, 0);
	ivec2 p = ivec2(gl_FragCoord.xy);
	vec3 c = resolved(p);
	if (feather) {
		int xm = max(p.x - 1, 0), xp = min(p.x + 1, size.x - 1);
		int ym = max(p.y - 1, 0), yp = min(p.y + 1, size.y - 1);
		float marked = 0.0;
		for (int y = ym; y <= yp; ++y)
			for (int x = xm; x <= xp; ++x)
				marked += texelFetch(marks, ivec2(x, y), 0).x;
		if (marked > 0.0) {
			vec3 top = resolved(ivec2(xm, ym)) + 2.0 * resolved(ivec2(p.x, ym)) +
			           resolved(ivec2(xp, ym));
			vec3 mid = resolved(ivec2(xm, p.y)) + 2.0 * c + resolved(ivec2(xp, p.y));
			vec3 bottom = resolved(ivec2(xm, yp)) + 2.0 * resolved(ivec2(p.x, yp)) +
			              resolved(ivec2(xp, yp));
			c = (top + 2.0 * mid + bottom) * (1.0 / 16.0);
		}
	}
	result = vec4(roundEven(clamp(c, 0.0, 255.0)) * (1.0 / 255.0), 1.0);
}
