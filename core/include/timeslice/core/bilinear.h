// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <algorithm>

#include <opencv2/core.hpp>

namespace timeslice::core {

/// \brief The four pixels and the weights of a bilinear read at a point.
///
/// The point is clamped to [0, cols - 1] x [0, rows - 1] (the border
/// replicated); (x0, y0) is its pixel, (x1, y1) the next one right and down
/// (the same pixel at the last column or row), (fx, fy) in [0, 1) the
/// fractions past (x0, y0). One tap serves several images of one size (an
/// image and its gradients).
struct BilinearTap {
	int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
	float fx = 0.0f, fy = 0.0f;
};

/// \brief The tap of the point (\p x, \p y) in an image of \p size.
/// \param[in] size The image size, at least 1x1.
/// \param[in] x,y The point, pixels (pixel centres at integers); finite.
inline BilinearTap bilinearTap(cv::Size size, float x, float y)
{
	x = std::clamp(x, 0.0f, static_cast<float>(size.width - 1));
	y = std::clamp(y, 0.0f, static_cast<float>(size.height - 1));
	BilinearTap tap;
	tap.x0 = static_cast<int>(x); // x >= 0: truncation is floor
	tap.y0 = static_cast<int>(y);
	tap.x1 = std::min(tap.x0 + 1, size.width - 1);
	tap.y1 = std::min(tap.y0 + 1, size.height - 1);
	tap.fx = x - static_cast<float>(tap.x0);
	tap.fy = y - static_cast<float>(tap.y0);
	return tap;
}

/// \brief (1 - fy) ((1 - fx) a + fx b) + fy ((1 - fx) c + fx d): the bilinear
/// blend of the top pair (a, b) and the bottom pair (c, d), in this order of
/// operations (which every sampler shares, so that they give the same bits).
template <typename T>
inline T bilinearBlend(const T &a, const T &b, const T &c, const T &d, float fx, float fy)
{
	return (1.0f - fy) * ((1.0f - fx) * a + fx * b) + fy * ((1.0f - fx) * c + fx * d);
}

/// \brief The bilinear read of \p image at \p tap.
///
/// \tparam Pixel The element type of the image: float (CV_32FC1),
///         cv::Vec2f (CV_32FC2: a field), cv::Vec3f (CV_32FC3) or cv::Vec3b
///         (CV_8UC3, read as float).
/// \return float for a one-channel image, cv::Vec2f for two channels,
///         cv::Vec3f for three.
template <typename Pixel> inline auto sampleBilinear(const cv::Mat &image, const BilinearTap &tap)
{
	if constexpr (std::is_same_v<Pixel, float> || std::is_same_v<Pixel, cv::Vec2f>) {
		const Pixel *r0 = image.ptr<Pixel>(tap.y0);
		const Pixel *r1 = image.ptr<Pixel>(tap.y1);
		return bilinearBlend(r0[tap.x0], r0[tap.x1], r1[tap.x0], r1[tap.x1], tap.fx,
		                     tap.fy);
	} else {
		static_assert(
		        std::is_same_v<Pixel, cv::Vec3f> || std::is_same_v<Pixel, cv::Vec3b>,
		        "sampleBilinear reads float, cv::Vec2f, cv::Vec3f or cv::Vec3b images");
		const Pixel *r0 = image.ptr<Pixel>(tap.y0);
		const Pixel *r1 = image.ptr<Pixel>(tap.y1);
		return bilinearBlend(cv::Vec3f(r0[tap.x0]), cv::Vec3f(r0[tap.x1]),
		                     cv::Vec3f(r1[tap.x0]), cv::Vec3f(r1[tap.x1]), tap.fx, tap.fy);
	}
}

/// \brief The bilinear read of \p image at (\p x, \p y), the border
/// replicated: sampleBilinear<Pixel>(image, bilinearTap(image.size(), x, y)).
template <typename Pixel> inline auto sampleBilinear(const cv::Mat &image, float x, float y)
{
	return sampleBilinear<Pixel>(image, bilinearTap(image.size(), x, y));
}

} // namespace timeslice::core
