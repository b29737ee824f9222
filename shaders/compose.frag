// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Blends the drawn layers (eq. 5.4-5.5 generalised): sum_k w_k c_k I_k over
// sum_k w_k c_k, the layers added in order as the CPU reference adds them,
// falling back to the un-warped blend sum_k w_k I_k(p) where no layer
// counts (images of weight 0 add nothing to either sum, so only the drawn
// layers are bound). Each layer is the winning fragment of its mesh: colour
// (rgb / 255, connectedness; RGBA16) and warped motion (RG32F, x = 1e30
// where no triangle covers the pixel).
//
// The renderer compiles one program per LAYERS (1 to 4) and FEATHER
// (defined or not), inserted after the #version line: software GL runs both
// sides of a branch, so what a draw does not need is left out of its
// program rather than skipped at run time. With FEATHER a pixel is marked
// where a layer's warped motion jumps by more than the threshold to a
// covered 4-neighbour, and the output is the float colour (rgb / 255,
// RGBA16) with the mark in alpha for feather.frag; without, the 8-bit
// result (ties to even).
#version 330 core

#ifndef LAYERS
#define LAYERS 4
#endif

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
uniform vec4 weights; // of the drawn layers, in order
uniform float threshold2;

layout(location = 0) out vec4 result;

const float kCoveredBelow = 1.0e29;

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
#ifdef FEATHER
	marked = marked || (p.x > 0 && differs(warped, w, p + ivec2(-1, 0))) ||
	         (p.x + 1 < size.x && differs(warped, w, p + ivec2(1, 0))) ||
	         (p.y > 0 && differs(warped, w, p + ivec2(0, -1))) ||
	         (p.y + 1 < size.y && differs(warped, w, p + ivec2(0, 1)));
#endif
}

vec3 pixel(sampler2D image, ivec2 p)
{
	return roundEven(255.0 * texelFetch(image, p, 0).rgb);
}

void main()
{
	ivec2 p = ivec2(gl_FragCoord.xy);
	ivec2 size = textureSize(warped0, 0);
	vec4 sum = vec4(0.0);
	bool marked = false;
	addLayer(colour0, warped0, weights.x, p, size, sum, marked);
#if LAYERS > 1
	addLayer(colour1, warped1, weights.y, p, size, sum, marked);
#endif
#if LAYERS > 2
	addLayer(colour2, warped2, weights.z, p, size, sum, marked);
#endif
#if LAYERS > 3
	addLayer(colour3, warped3, weights.w, p, size, sum, marked);
#endif
	vec3 c;
	if (sum.a > 0.0) {
		c = sum.rgb * (1.0 / sum.a);
	} else {
		c = weights.x * pixel(image0, p);
#if LAYERS > 1
		c += weights.y * pixel(image1, p);
#endif
#if LAYERS > 2
		c += weights.z * pixel(image2, p);
#endif
#if LAYERS > 3
		c += weights.w * pixel(image3, p);
#endif
	}
	c = clamp(c, 0.0, 255.0);
#ifdef FEATHER
	result = vec4(c * (1.0 / 255.0), marked ? 1.0 : 0.0);
#else
	result = vec4(roundEven(c) * (1.0 / 255.0), 1.0);
#endif
}
