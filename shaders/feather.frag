// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Feathering (seed paper 5.3): where a mark (a motion discontinuity found by
// compose.frag) lies in the 3x3 neighbourhood, the blended colour is
// replaced by its 3x3 binomial low-pass (indices clamped to the image); all
// other pixels pass unchanged. Rounds to 8 bits (ties to even).
#version 330 core

// compose.frag's output: rgb / 255, a = mark (RGBA16, GL_LINEAR, clamped to
// the edge).
uniform sampler2D colour;

layout(location = 0) out vec4 result;

void main()
{
	ivec2 size = textureSize(colour, 0);
	ivec2 p = ivec2(gl_FragCoord.xy);
	// Four bilinear samples at the corners of pixel p (integer texel
	// corners, so the weights are 1/2 x 1/2) each average the marks of a 2x2
	// block: together they cover the 3x3 neighbourhood (clamped to the
	// image) and are non-zero iff a mark is in it.
	vec2 texel = 1.0 / vec2(size);
	vec2 corner = vec2(p) * texel;
	float marked = texture(colour, corner).a + texture(colour, corner + vec2(texel.x, 0.0)).a +
	               texture(colour, corner + vec2(0.0, texel.y)).a +
	               texture(colour, corner + texel).a;
	vec3 c;
	if (marked > 0.0) {
		int xm = max(p.x - 1, 0), xp = min(p.x + 1, size.x - 1);
		int ym = max(p.y - 1, 0), yp = min(p.y + 1, size.y - 1);
		vec3 top = texelFetch(colour, ivec2(xm, ym), 0).rgb +
		           2.0 * texelFetch(colour, ivec2(p.x, ym), 0).rgb +
		           texelFetch(colour, ivec2(xp, ym), 0).rgb;
		vec3 mid = texelFetch(colour, ivec2(xm, p.y), 0).rgb +
		           2.0 * texelFetch(colour, p, 0).rgb + texelFetch(colour, ivec2(xp, p.y), 0).rgb;
		vec3 bottom = texelFetch(colour, ivec2(xm, yp), 0).rgb +
		              2.0 * texelFetch(colour, ivec2(p.x, yp), 0).rgb +
		              texelFetch(colour, ivec2(xp, yp), 0).rgb;
		c = (top + 2.0 * mid + bottom) * (1.0 / 16.0);
	} else {
		c = texelFetch(colour, p, 0).rgb;
	}
	result = vec4(roundEven(clamp(255.0 * c, 0.0, 255.0)) * (1.0 / 255.0), 1.0);
}
