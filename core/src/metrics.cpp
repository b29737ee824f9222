// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/metrics.h"

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace timeslice::core {

double psnr(const cv::Mat &a, const cv::Mat &b)
{
	CV_Assert(a.size() == b.size() && a.type() == b.type());
	cv::Mat diff;
	cv::absdiff(a, b, diff);
	diff.convertTo(diff, CV_64F);
	const double mse = cv::mean(diff.mul(diff)).dot(cv::Scalar::all(1.0)) / a.channels();
	if (mse <= 0.0)
		return std::numeric_limits<double>::infinity();
	return 10.0 * std::log10(255.0 * 255.0 / mse);
}

namespace {

cv::Mat luma(const cv::Mat &bgr)
{
	cv::Mat grey;
	if (bgr.channels() == 3) {
		// BT.601 weights on the 8-bit values, kept in float (no rounding).
		cv::Mat f;
		bgr.convertTo(f, CV_64FC3);
		cv::transform(f, grey, cv::Matx13d(0.114, 0.587, 0.299));
	} else {
		bgr.convertTo(grey, CV_64F);
	}
	return grey;
}

} // namespace

double ssim(const cv::Mat &a, const cv::Mat &b)
{
	CV_Assert(a.size() == b.size() && a.type() == b.type());
	const double c1 = (0.01 * 255) * (0.01 * 255);
	const double c2 = (0.03 * 255) * (0.03 * 255);
	const cv::Mat x = luma(a), y = luma(b);
	auto blur = [](const cv::Mat &m) {
		cv::Mat out;
		cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REFLECT);
		return out;
	};
	const cv::Mat mx = blur(x), my = blur(y);
	const cv::Mat mx2 = mx.mul(mx), my2 = my.mul(my), mxy = mx.mul(my);
	const cv::Mat sx2 = blur(x.mul(x)) - mx2;
	const cv::Mat sy2 = blur(y.mul(y)) - my2;
	const cv::Mat sxy = blur(x.mul(y)) - mxy;
	cv::Mat num = (2 * mxy + c1).mul(2 * sxy + c2);
	cv::Mat den = (mx2 + my2 + c1).mul(sx2 + sy2 + c2);
	cv::Mat map;
	cv::divide(num, den, map);
	return cv::mean(map)[0];
}

} // namespace timeslice::core
