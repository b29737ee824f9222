// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The order of a rig's cameras along a line or arc, from their images, for
// takes whose rig file does not place the cameras.
#pragma once

#include <cstddef>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief How unlike two views of one instant are: the mean absolute
/// difference of their grey images, blurred and shrunk to 64 pixels wide
/// (so that the small shift between neighbouring views costs little and a
/// wider baseline costs more), in grey levels.
/// \retval ErrorCode::InvalidArgument Empty images, or of different sizes.
Result<double> viewDissimilarity(const cv::Mat &a, const cv::Mat &b);

/// \brief The order of cameras along a rig from one image each (taken at
/// about one instant): the open path through every camera whose adjacent
/// views are least unlike (the sum of viewDissimilarity() along the path is
/// smallest). Exact by dynamic programming over subsets for up to 16
/// cameras; beyond that the nearest-neighbour path from every start,
/// improved by 2-opt. Of the path and its reverse, the one starting with
/// the lower camera index is returned, so the result is deterministic.
/// \param[in] images One BGR or grey image per camera, all of one size.
/// \return Camera indices in rig order.
/// \retval ErrorCode::InvalidArgument Fewer than two images, or as
///         viewDissimilarity().
Result<std::vector<std::size_t>> estimateCameraOrder(const std::vector<cv::Mat> &images);

} // namespace timeslice::core
