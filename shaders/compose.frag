// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Blends the drawn layers (eq. 5.4-5.5 generalised): sum_k w_k c_k I_k over
// sum_k w_k c_k, the layers added in order as the CPU reference adds them,
// falling back to the un-warped blend sum_i w_i I_i(p) where no layer counts.
// Each layer is the winning fragment of its mesh: colour (rgb / 255,
// connectedness; RGBA16) and warped motion (RG32F, x = kUncovered where no
// triangle covers the pixel). With feathering, a pixel is marked where a
// layer's warped motion jumps by more than the threshold to a covered
// 4-neighbour; the output then keeps the float colour (rgb / 255, RGBA16)
// with the mark in alpha for feather.frag. Without, it is the 8-bit result
// (ties to even).
#version 330 core

uniform sampler2D colour0;
uniform sampler2D colour1;
uniform sampler2D colour2;
uniform sampler2D colour3;
uniform sampler2D warped0;
uniform sampler2D warped1;
uniform sampler2D warped2;
uniform sampler2D warped3;
uniform sampler2D image0;
uniform sampler2D image1;
uniform sampler2D image2;
uniform sampler2D image3;
uniform vec4 weights; // 0 for absent images; a layer is drawn iff its weight > 0
uniform bool feather;
uniform float threshold2;

layout(location = 0) out vec4 result;

const float kCoveredBelow = 1.0e29; // the clear value of the warped targets is 1e30

bool differs(sampler2D warped, vec2 motion, ivec2 q)
{
	vec2 other = texelFetch(warped, q, 0).xy;
	if (!(other.x < kCoveredBelow))
		return false;
	vec2 delta = motion - other;
	return delta.x * delta.x + delta.y * delta.y > threshold2;
}

void addLayer(sampler2D colour, sampler2D warped, float weight, ivec2 p, ivec2 size,
              inout vec4 sum, inout bool marked)
{
	vec2 w = texelFetch(warped, p, 0).xy;
	if (!(w.x < kCoveredBelow))
		return; // not covered: adds nothing
	vec4 c = texelFetch(colour, p, 0);
	float wc = weight * c.a;
	if (wc > 0.0)
		sum += vec4(wc * (255.0 * c.rgb), wc);
	if (feather && !marked)
		marked = (p.x > 0 && differs(warped, w, p + ivec2(-1, 0))) ||
		         (p.x + 1 < size.x && differs(warped, w, p + ivec2(1, 0))) ||
		         (p.y > 0 && differs(warped, w, p + ivec2(0, -1))) ||
		         (p.y + 1 < size.y && differs(warped, w, p + ivec2(0, 1)));
}

void main()
{
	ivec2 p = ivec2(gl_FragCoord.xy);
	ivec2 size = textureSize(warped0, 0);
	vec4 sum = vec4(0.0);
	bool marked = false;
	if (weights.x > 0.0)
		addLayer(colour0, warped0, weights.x, p, size, sum, marked);
	if (weights.y > 0.0)
		addLayer(colour1, warped1, weights.y, p, size, sum, marked);
	if (weights.z > 0.0)
		addLayer(colour2, warped2, weights.z, p, size, sum, marked);
	if (weights.w > 0.0)
		addLayer(colour3, warped3, weights.w, p, size, sum, marked);
	vec3 c;
	if (sum.a > 0.0) {
		c = sum.rgb * (1.0 / sum.a);
	} else {
		// Unnormalised first: the same floats as the CPU's sum.
		c = weights.x * roundEven(255.0 * texelFetch(image0, p, 0).rgb);
		c += weights.y * roundEven(255.0 * texelFetch(image1, p, 0).rgb);
		if (weights.z > 0.0)
			c += weights.z * roundEven(255.0 * texelFetch(image2, p, 0).rgb);
		if (weights.w > 0.0)
			c += weights.w * roundEven(255.0 * texelFetch(image3, p, 0).rgb);
	}
	c = clamp(c, 0.0, 255.0);
	result = feather ? vec4(c * (1.0 / 255.0), marked ? 1.0 : 0.0)
	                 : vec4(roundEven(c) * (1.0 / 255.0), 1.0);
}
