// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <filesystem>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief A user correction (seed paper ch. 4.5): a region of image A that
/// corresponds to a region of image B. Edglets inside regionInA may only be
/// matched to edglets inside regionInB, and edglets inside regionInB may only
/// be matched from regionInA.
struct RegionCorrespondence {
	std::vector<cv::Point2f> regionInA; ///< Closed polygon, pixels of A, >= 3 points.
	std::vector<cv::Point2f> regionInB; ///< Closed polygon, pixels of B, >= 3 points.
};

/// \brief All user corrections for one image pair; part of the solver input.
struct Constraints {
	std::vector<RegionCorrespondence> regions;

	bool empty() const { return regions.empty(); }
	/// The same corrections seen from B to A (regions swapped).
	Constraints reversed() const;
};

/// \brief Reads constraints from a YAML file:
/// \code
/// version: 1
/// regions:
///   - a: [[x, y], [x, y], [x, y], ...]
///     b: [[x, y], [x, y], [x, y], ...]
/// \endcode
/// \retval ErrorCode::NotFound, ErrorCode::InvalidData with file, line and column.
Result<Constraints> readConstraints(const std::filesystem::path &path);

/// \brief Writes constraints in the format readConstraints() reads.
Result<void> writeConstraints(const std::filesystem::path &path, const Constraints &constraints);

} // namespace timeslice::core
