// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Adds one drawn layer to the blend (additive float blending, layers in
// order): weight * connectedness * colour and its weight, and the feathering
// mark where the warped motion jumps by more than the threshold to a covered
// 4-neighbour.
#version 330 core

uniform sampler2D layerColour;
uniform sampler2D layerWarped;
uniform float weight;
uniform bool feather;
uniform float threshold2;

layout(location = 0) out vec4 blend; // rgb = sum w c I, a = sum w c
layout(location = 1) out float mark;

bool differs(vec2 motion, ivec2 q)
{
	vec4 other = texelFetch(layerWarped, q, 0);
	if (other.z <= 0.0)
		return false;
	vec2 delta = motion - other.xy;
	return delta.x * delta.x + delta.y * delta.y > threshold2;
}

void main()
{
	ivec2 size = textureSize(layerColour, 0);
	ivec2 p = ivec2(gl_FragCoord.xy);
	vec4 w = texelFetch(layerWarped, p, 0);
	if (w.z <= 0.0)
		discard; // not covered: adds nothing
	vec4 c = texelFetch(layerColour, p, 0);
	float wc = weight * c.a;
	blend = wc > 0.0 ? vec4(wc * c.rgb, wc) : vec4(0.0);
	mark = 0.0;
	if (feather &&
	    ((p.x > 0 && differs(w.xy, p + ivec2(-1, 0))) ||
	     (p.x + 1 < size.x && differs(w.xy, p + ivec2(1, 0))) ||
	     (p.y > 0 && differs(w.xy, p + ivec2(0, -1))) ||
	     (p.y + 1 < size.y && differs(w.xy, p + ivec2(0, 1)))))
		mark = 1.0;
}
