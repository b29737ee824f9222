// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/confidence.h"

namespace timeslice::effects {

cv::Mat confidenceFromValidity(const cv::Mat &valid, float invalidConfidence)
{
	cv::Mat confidence;
	if (!valid.empty())
		valid.convertTo(confidence, CV_32F, (1.0 - invalidConfidence) / 255.0,
		                invalidConfidence);
	return confidence;
}

} // namespace timeslice::effects
