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
// result (ties to even). With QUAD_DERIVATIVES (defined by the renderer)
// and a driver that has fine derivatives, the neighbour inside the pixel's
// 2x2 quad comes from them rather than from a fetch: the same marks from
// half the neighbour fetches.
#version 330 core
#if defined(FEATHER) && defined(QUAD_DERIVATIVES) && defined(GL_ARB_derivative_control)
#extension GL_ARB_derivative_control : enable
#define FINE_DERIVATIVES 1
#endif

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

bool jumps(vec2 delta)
{
	return delta.x * delta.x + delta.y * delta.y > threshold2;
}

bool differs(sampler2D warped, vec2 motion, ivec2 q)
{
	vec2 other = texelFetch(warped, q, 0).xy;
	return other.x < kCoveredBelow && jumps(motion - other);
}

// A drawn layer at p: its warped motion, whether a triangle covers p and
// (FEATHER) whether the motion jumps to a covered 4-neighbour. Called in
// uniform control flow, as derivatives need.
struct Layer {
	vec2 motion;
	bool covered;
	bool marked;
};

Layer readLayer(sampler2D warped, ivec2 p, ivec2 size)
{
	Layer l;
	l.motion = texelFetch(warped, p, 0).xy;
	l.covered = l.motion.x < kCoveredBelow;
	l.marked = false;
#ifdef FEATHER
	bool left = p.x > 0, right = p.x + 1 < size.x;
	bool below = p.y > 0, above = p.y + 1 < size.y;
#ifdef FINE_DERIVATIVES
	// A fine derivative is the difference of the two pixels of a quad's
	// row (or column), the same subtraction a fetch would make up to its
	// sign, which neither the jump's square nor the coverage test sees.
	// The pixel's other neighbour, outside the quad, is fetched.
	bvec2 odd = bvec2(p & 1);
	float covered = l.covered ? 1.0 : 0.0;
	vec2 dx = dFdxFine(l.motion), dy = dFdyFine(l.motion);
	bool coveredX = dFdxFine(covered) == 0.0, coveredY = dFdyFine(covered) == 0.0;
	l.marked = l.covered &&
	           (((odd.x || right) && coveredX && jumps(dx)) ||
	            ((odd.y || above) && coveredY && jumps(dy)) ||
	            ((odd.x ? right : left) &&
	             differs(warped, l.motion, p + ivec2(odd.x ? 1 : -1, 0))) ||
	            ((odd.y ? above : below) &&
	             differs(warped, l.motion, p + ivec2(0, odd.y ? 1 : -1))));
#else
	l.marked = l.covered && ((left && differs(warped, l.motion, p + ivec2(-1, 0))) ||
	                         (right && differs(warped, l.motion, p + ivec2(1, 0))) ||
	                         (below && differs(warped, l.motion, p + ivec2(0, -1))) ||
	                         (above && differs(warped, l.motion, p + ivec2(0, 1))));
#endif
#endif
	return l;
}

void addLayer(sampler2D colour, Layer l, float weight, ivec2 p, inout vec4 sum,
              inout bool marked)
{
	if (!l.covered)
		return; // not covered: adds nothing
	vec4 c = texelFetch(colour, p, 0);
	float wc = weight * c.a;
	if (wc > 0.0)
		sum += vec4(wc * (255.0 * c.rgb), wc);
	marked = marked || l.marked;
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
	Layer l0 = readLayer(warped0, p, size);
#if LAYERS > 1
	Layer l1 = readLayer(warped1, p, size);
#endif
#if LAYERS > 2
	Layer l2 = readLayer(warped2, p, size);
#endif
#if LAYERS > 3
	Layer l3 = readLayer(warped3, p, size);
#endif
	addLayer(colour0, l0, weights.x, p, sum, marked);
#if LAYERS > 1
	addLayer(colour1, l1, weights.y, p, sum, marked);
#endif
#if LAYERS > 2
	addLayer(colour2, l2, weights.z, p, sum, marked);
#endif
#if LAYERS > 3
	addLayer(colour3, l3, weights.w, p, sum, marked);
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
