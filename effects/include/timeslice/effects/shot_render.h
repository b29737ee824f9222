// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Rendering a shot through a take's lattice: every output frame is the
// weighted sum of its samples' virtual views, accumulated in floating point.
#pragma once

#include <cstddef>
#include <list>
#include <map>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/lattice.h"
#include "timeslice/core/lattice_fields.h"
#include "timeslice/core/result.h"
#include "timeslice/effects/interpolator.h"
#include "timeslice/effects/shot.h"

namespace timeslice::effects {

/// \brief Checks that \p shot was made for the take \p take and that its
/// limits lie inside \p lattice.
/// \retval core::ErrorCode::InvalidArgument The shot names another take
///         (name or start time differ), or a limit lies outside the
///         lattice's s range or common time span (the message gives both).
core::Result<void> checkShotAgainst(const Shot &shot, const core::TakeManifest &take,
                                    const core::Lattice &lattice);

/// \brief The lattice samples of every sample of \p frame (see locateSample()).
/// \retval As locateSample().
core::Result<std::vector<std::pair<core::LatticeSample, double>>>
frameLatticeSamples(const core::Lattice &lattice, const Shot &shot, int frame);

/// \brief Every pair of nodes the shot's samples blend, each once, sorted:
/// the fields to solve before rendering (a frozen moment needs a row of
/// pairs, not the whole lattice).
/// \retval core::ErrorCode::InvalidArgument A sample lies outside the lattice.
core::Result<std::vector<core::NodePair>> shotPairs(const core::Lattice &lattice, const Shot &shot);

/// \brief Renders shots frame by frame. Keeps the last few inputs it set
/// (consecutive samples of a frame, and consecutive frames, mostly blend
/// the same nodes), so a long exposure of hundreds of samples costs one
/// render per sample, not one load of its fields.
/// \context One thread: the interpolator's (GL contexts are per thread).
class ShotRenderer
{
public:
	/// \param[in] interpolator Borrowed for the renderer's life.
	/// \param[in] solveMissing Solve fields the cache lacks (else fail,
	///            naming the pair).
	ShotRenderer(Interpolator &interpolator, const core::Lattice &lattice,
	             const core::LatticeFields &fields, bool solveMissing,
	             const RenderOptions &options = {});

	/// \brief Output frame \p frame of \p shot: CV_32FC3, BGR in [0, 255],
	/// the samples' views summed with their weights, resized to the shot's
	/// size where the take's differs (area filter).
	/// \retval As LatticeFields::fields(), Interpolator::render(), and
	///         InvalidArgument for a sample outside the lattice.
	core::Result<cv::Mat> renderFrame(const Shot &shot, int frame);

	/// \brief Samples rendered so far (all frames).
	std::size_t samplesRendered() const { return samples_; }

private:
	core::Result<cv::Mat> renderSample(const core::LatticeSample &sample);

	Interpolator &interpolator_;
	const core::Lattice &lattice_;
	const core::LatticeFields &fields_;
	bool solveMissing_;
	RenderOptions options_;
	std::vector<std::size_t> inputNodes_; ///< The nodes of the interpolator's input.
	std::size_t samples_ = 0;
};

/// \brief \p frame (CV_32FC3 in [0, 255]) rounded to CV_8UC3.
cv::Mat toBgr8(const cv::Mat &frame);

} // namespace timeslice::effects
