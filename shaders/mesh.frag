// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Colour of one warped fragment: the bilinear sample of the layer's image at
// the interpolated source point, filtered by hand on the texels' integer
// values so it matches core::sampleBilinear() (core/bilinear.h), which the
// CPU renderer reads its images with (hardware filtering quantises its
// weights, and Mesa's llvmpipe its result too).
#version 330 core

uniform sampler2D image; // GL_RGBA8

noperspective in vec2 sourcePoint;
noperspective in float connectedness;
noperspective in vec2 motion;

layout(location = 0) out vec4 colour; // rgb / 255 (RGBA16), a = connectedness
layout(location = 1) out vec2 warped; // the warped motion (RG32F; covered)

vec3 texel(ivec2 p)
{
	return roundEven(255.0 * texelFetch(image, p, 0).rgb);
}

void main()
{
	ivec2 size = textureSize(image, 0);
	vec2 s = clamp(sourcePoint, vec2(0.0), vec2(size - 1));
	ivec2 p0 = ivec2(s);
	vec2 f = s - vec2(p0);
	ivec2 p1 = min(p0 + 1, size - 1);
	vec3 top = (1.0 - f.x) * texel(p0) + f.x * texel(ivec2(p1.x, p0.y));
	vec3 bottom = (1.0 - f.x) * texel(ivec2(p0.x, p1.y)) + f.x * texel(p1);
	colour = vec4(((1.0 - f.y) * top + f.y * bottom) * (1.0 / 255.0), connectedness);
	warped = motion;
}
