// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/flanks.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "timeslice/core/bilinear.h"

namespace timeslice::core {

Validation FlankOptions::validate() const
{
	std::string message;
	if (!(std::isfinite(offset) && offset > 0.0f && offset <= 16.0f))
		message += "offset must be in (0, 16] pixels; ";
	if (!(std::isfinite(sigma) && sigma >= 0.0 && sigma <= 8.0))
		message += "sigma must be in [0, 8] pixels; ";
	if (message.empty())
		return {};
	return { Validity::Invalid, "FlankOptions: " + message };
}

namespace {

float labDistance(const float *a, const float *b)
{
	const float dl = a[0] - b[0], da = a[1] - b[1], db = a[2] - b[2];
	return std::sqrt(dl * dl + da * da + db * db);
}

} // namespace

Result<cv::Mat> computeFlankColours(const cv::Mat &input, const std::vector<Edglet> &edglets,
                                    const FlankOptions &options)
{
	const FlankOptions &o = options;
	if (const Validation v = o.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, "computeFlankColours: " + v.message);
	if (input.empty() || (input.type() != CV_8UC3 && input.type() != CV_32FC3))
		return makeError(ErrorCode::InvalidArgument,
		                 "computeFlankColours: the image must be a non-empty CV_8UC3 "
		                 "(BGR) or CV_32FC3 (CIE Lab)");
	for (const Edglet &e : edglets)
		if (!std::isfinite(e.position.x) || !std::isfinite(e.position.y) ||
		    !std::isfinite(e.orientation))
			return makeError(ErrorCode::InvalidArgument,
			                 "computeFlankColours: an edglet has a non-finite position "
			                 "or orientation");

	cv::Mat lab(static_cast<int>(edglets.size()), kFlankColumns, CV_32F);
	if (edglets.empty())
		return lab;
	cv::Mat image = input;
	if (input.type() == CV_8UC3) {
		input.convertTo(image, CV_32F, 1.0 / 255.0);
		cv::cvtColor(image, image, cv::COLOR_BGR2Lab);
	}
	if (o.sigma > 0.0) {
		// Not in place: the image may be the caller's Lab.
		cv::Mat blurred;
		cv::GaussianBlur(image, blurred, cv::Size(0, 0), o.sigma, o.sigma,
		                 cv::BORDER_REPLICATE);
		image = blurred;
	}
	for (int i = 0; i < lab.rows; ++i) {
		const Edglet &e = edglets[i];
		const cv::Point2f n(std::cos(e.orientation) * o.offset,
		                    std::sin(e.orientation) * o.offset);
		const cv::Vec3f ahead =
		        sampleBilinear<cv::Vec3f>(image, e.position.x + n.x, e.position.y + n.y);
		const cv::Vec3f behind =
		        sampleBilinear<cv::Vec3f>(image, e.position.x - n.x, e.position.y - n.y);
		float *row = lab.ptr<float>(i);
		for (int c = 0; c < 3; ++c) {
			row[c] = ahead[c];
			row[3 + c] = behind[c];
		}
	}
	return lab;
}

float flankDistance(const float *a, const float *b, bool opposite)
{
	const float *b0 = opposite ? b + 3 : b;
	const float *b1 = opposite ? b : b + 3;
	return (labDistance(a, b0) + labDistance(a + 3, b1)) * (0.5f / 100.0f);
}

} // namespace timeslice::core
