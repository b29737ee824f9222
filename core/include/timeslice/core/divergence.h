// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <algorithm>

#include <opencv2/core.hpp>

namespace timeslice::core {

/// \brief The divergence of a 2-vector field at one pixel, by central
/// differences at +-radius with the indices clamped to the field:
///
///     div(x, y) = (u(x + r, y) - u(x - r, y)) / 2r + (v(x, y + r) - v(x, y - r)) / 2r
///
/// evaluated in float as du * (1 / 2r) + dv * (1 / 2r), the one order of
/// operations every caller shares (the CPU renderer's connectedness and mesh,
/// the GL renderer's packed fields), so that they give the same bits.
/// \tparam At Callable (int x, int y) -> cv::Vec2f, the field's (u, v).
/// \param[in] at The field; read only at (x +- r, y) and (x, y +- r), clamped.
/// \param[in] x,y The pixel, inside \p size.
/// \param[in] size The field's size.
/// \param[in] radius r >= 1, pixels.
/// \return The divergence (non-finite where the field is).
template <typename At>
inline float divergenceAt(const At &at, int x, int y, cv::Size size, int radius)
{
	const float invTwoR = 1.0f / static_cast<float>(2 * radius);
	const float du =
	        at(std::min(x + radius, size.width - 1), y)[0] - at(std::max(x - radius, 0), y)[0];
	const float dv =
	        at(x, std::min(y + radius, size.height - 1))[1] - at(x, std::max(y - radius, 0))[1];
	return du * invTwoR + dv * invTwoR;
}

/// \brief divergenceAt() of a CV_32FC2 field at (\p x, \p y).
inline float divergenceAt(const cv::Mat &field, int x, int y, int radius)
{
	return divergenceAt([&field](int fx, int fy) { return field.ptr<cv::Vec2f>(fy)[fx]; }, x, y,
	                    field.size(), radius);
}

} // namespace timeslice::core
