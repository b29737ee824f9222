// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// One warped fragment. Within a triangle of the per-pixel mesh the
// barycentric weights of the output pixel are those of its source point in
// the source triangle, so the fragment finds that triangle (the quad's T0
// above its v00-v11 diagonal, T1 below) and interpolates the connectedness,
// the motion and its magnitude (the depth: faster in front) from its three
// vertices, as cpu_renderer.cpp does, also when the mesh drawn is a
// simplified one (gl_mesh.cpp).
//
// Each field texel holds (u, v, div, confidence): div is the field's
// divergence at the render's connectedness radius (linear, so the layer's
// div(D) = sum_k s_k div_k), confidence that of the layer's image. With no
// field (the only image with a positive weight) D = 0 and the confidence
// comes from its own texture.
//
// The colour is the bilinear sample of the image at the source point,
// filtered by hand on integer texels (hardware filtering quantises its
// weights).
#version 330 core

uniform sampler2D field0;
uniform sampler2D field1;
uniform sampler2D field2;
uniform sampler2D confidence;
uniform usampler2D image;
uniform int termCount;
uniform vec3 scales;
uniform ivec2 size;
uniform float minConnectedness;

noperspective in vec2 sourcePoint;

layout(location = 0) out vec4 colour; // rgb 0..255, a = connectedness
layout(location = 1) out vec4 warped; // xy = warped motion, z = 1 (covered)

// (u, v, connectedness, |D|) of the vertex at pixel q (clamped).
vec4 vertexAt(ivec2 q)
{
	ivec2 p = clamp(q, ivec2(0), size - 1);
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
	float c = clamp(1.0 - sum.z * sum.z, 0.0, 1.0);
	return vec4(sum.xy, max(c, minConnectedness) * sum.w, sqrt(dot(sum.xy, sum.xy)));
}

void main()
{
	vec2 corner = floor(sourcePoint);
	ivec2 q = ivec2(corner);
	vec2 f = sourcePoint - corner;
	vec4 v00 = vertexAt(q);
	vec4 v11 = vertexAt(q + ivec2(1, 1));
	vec4 attributes;
	if (f.x >= f.y) {
		vec4 v10 = vertexAt(q + ivec2(1, 0));
		attributes = v00 + f.x * (v10 - v00) + f.y * (v11 - v10);
	} else {
		vec4 v01 = vertexAt(q + ivec2(0, 1));
		attributes = v00 + f.y * (v01 - v00) + f.x * (v11 - v01);
	}
	// Depth: a larger magnitude is nearer; 0 stays above the cleared depth 0.
	// Scaling by a power of two keeps the order exact.
	gl_FragDepth = min(exp2(-20.0) + attributes.w * exp2(-17.0), 1.0);

	vec2 s = clamp(sourcePoint, vec2(0.0), vec2(size - 1));
	ivec2 p0 = ivec2(s);
	vec2 t = s - vec2(p0);
	ivec2 p1 = min(p0 + 1, size - 1);
	vec3 i00 = vec3(texelFetch(image, p0, 0).rgb);
	vec3 i10 = vec3(texelFetch(image, ivec2(p1.x, p0.y), 0).rgb);
	vec3 i01 = vec3(texelFetch(image, ivec2(p0.x, p1.y), 0).rgb);
	vec3 i11 = vec3(texelFetch(image, p1, 0).rgb);
	vec3 top = (1.0 - t.x) * i00 + t.x * i10;
	vec3 bottom = (1.0 - t.x) * i01 + t.x * i11;
	colour = vec4((1.0 - t.y) * top + t.y * bottom, attributes.z);
	warped = vec4(attributes.xy, 1.0, 0.0);
}
