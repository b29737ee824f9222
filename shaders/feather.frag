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
	// corners, so the weights are 1/2 x 1/2) each average a 2x2 block:
	// together they weigh the 3x3 neighbourhood (clamped to the image) by
	// [1 2 1] x [1 2 1] / 16, the low-pass itself, and their marks (alpha)
	// are non-zero iff a mark is in it. Both sides of a branch cost the
	// same on software GL, so the low-pass is always computed.
	vec2 texel = 1.0 / vec2(size);
	vec2 corner = vec2(p) * texel;
	vec4 sum = texture(colour, corner) + texture(colour, corner + vec2(texel.x, 0.0)) +
	           texture(colour, corner + vec2(0.0, texel.y)) + texture(colour, corner + texel);
	vec3 c = sum.a > 0.0 ? sum.rgb * 0.25 : texelFetch(colour, p, 0).rgb;
	result = vec4(roundEven(clamp(255.0 * c, 0.0, 255.0)) * (1.0 / 255.0), 1.0);
}
