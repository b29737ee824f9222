// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/confidence.h"

#include <cmath>

namespace timeslice::effects {

cv::Mat confidenceFromValidity(const cv::Mat &valid, float invalidConfidence)
{
	cv::Mat confidence;
	if (!valid.empty())
		valid.convertTo(confidence, CV_32F, (1.0 - invalidConfidence) / 255.0,
		                invalidConfidence);
	return confidence;
}

RenderableField renderableField(const cv::Mat &flow, const cv::Mat &valid, float invalidConfidence)
{
	RenderableField out;
	out.confidence = valid.empty() ? cv::Mat(flow.size(), CV_32F, cv::Scalar(1.0))
	                               : confidenceFromValidity(valid, invalidConfidence);
	out.field = flow.clone();
	for (int y = 0; y < out.field.rows; ++y) {
		auto *f = out.field.ptr<cv::Vec2f>(y);
		float *c = out.confidence.ptr<float>(y);
		for (int x = 0; x < out.field.cols; ++x)
			if (!std::isfinite(f[x][0]) || !std::isfinite(f[x][1])) {
				f[x] = cv::Vec2f(0.0f, 0.0f);
				c[x] = 0.0f;
			}
	}
	return out;
}

} // namespace timeslice::effects
