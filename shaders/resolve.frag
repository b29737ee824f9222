// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Normalises the blend (eq. 5.5) and falls back to the un-warped blend
// sum_i w_i I_i(p) where no layer counts. Writes the float colour for
// feather.frag, or, without feathering, the 8-bit result (ties to even).
#version 330 core

uniform sampler2D blend;
uniform usampler2D image0;
uniform usampler2D image1;
uniform usampler2D image2;
uniform usampler2D image3;
uniform vec4 weights; // 0 for absent images
uniform bool rounded;

layout(location = 0) out vec4 result;

void main()
{
	ivec2 p = ivec2(gl_FragCoord.xy);
	vec4 b = texelFetch(blend, p, 0);
	vec3 c;
	if (b.a > 0.0) {
		c = b.rgb * (1.0 / b.a);
	} else {
		// Layer order, as the CPU reference adds them.
		c = weights.x * vec3(texelFetch(image0, p, 0).rgb);
		c += weights.y * vec3(texelFetch(image1, p, 0).rgb);
		if (weights.z > 0.0)
			c += weights.z * vec3(texelFetch(image2, p, 0).rgb);
		if (weights.w > 0.0)
			c += weights.w * vec3(texelFetch(image3, p, 0).rgb);
	}
	result = rounded ? vec4(roundEven(clamp(c, 0.0, 255.0)) * (1.0 / 255.0), 1.0) : vec4(c, 1.0);
}
