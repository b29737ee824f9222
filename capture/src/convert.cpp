// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "convert.h"

#include <opencv2/imgproc.hpp>

namespace timeslice::capture::internal {

void convertFromBgr(const cv::Mat &bgr, PixelFormat format, std::uint8_t *out)
{
	const int w = bgr.cols, h = bgr.rows;
	switch (format) {
	case PixelFormat::Bgr8: {
		cv::Mat dst = core::frameMat(format, w, h, out);
		bgr.copyTo(dst);
		break;
	}
	case PixelFormat::Mono8: {
		cv::Mat dst = core::frameMat(format, w, h, out);
		cv::cvtColor(bgr, dst, cv::COLOR_BGR2GRAY);
		break;
	}
	case PixelFormat::BayerRggb8:
		for (int y = 0; y < h; ++y) {
			const std::uint8_t *src = bgr.ptr<std::uint8_t>(y);
			std::uint8_t *row =
			        out + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
			const int even = (y % 2 == 0) ? 2 : 1;
			const int odd = (y % 2 == 0) ? 1 : 0;
			for (int x = 0; x + 1 < w; x += 2) {
				row[x] = src[3 * x + even];
				row[x + 1] = src[3 * x + 3 + odd];
			}
		}
		break;
	}
}

} // namespace timeslice::capture::internal
