// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Rendering a shot through a take's lattice: every output frame is the
// weighted sum of its samples' virtual views, accumulated in floating point.
#pragma once

#include <cstddef>
#include <filesystem>
#include <list>
#include <map>
#include <optional>
#include <string>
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
	/// \param[in] interpolator Borrowed for the renderer's life, and used by
	///            nothing else meanwhile (the renderer keeps track of the
	///            input it set).
	/// \param[in] solveMissing Solve fields the cache lacks (else fail,
	///            naming the pair).
	/// \param[in] shotFolder The folder of the shot file, against which a
	///            relative Restoration::mask is resolved (empty: the
	///            working directory).
	ShotRenderer(Interpolator &interpolator, const core::Lattice &lattice,
	             const core::LatticeFields &fields, bool solveMissing,
	             const RenderOptions &options = {}, std::filesystem::path shotFolder = {});

	/// \brief Output frame \p frame of \p shot: CV_32FC3, BGR in [0, 255],
	/// the samples' views summed with their weights, resized to the shot's
	/// size where the take's differs (area filter).
	///
	/// With Shot::motionCompensation, each sample's view is moved so that
	/// the region's content stays where it was at the region's anchor time:
	/// points of the region are followed through the camera's temporal
	/// fields (frame to frame, where the fields call them consistent), and
	/// the similarity transform that best maps their places at the anchor
	/// to their places at the sample's time (RANSAC) is undone on the whole
	/// view. The shot must stay at one camera.
	///
	/// With Shot::restoration, the frame is the recorded frame with the
	/// mask's pixels replaced by the view interpolated at its time from the
	/// camera's previous and next frames (the damaged frame itself is never
	/// read inside the mask, nor used for the field).
	/// \retval As LatticeFields::fields(), Interpolator::render(), and
	///         InvalidArgument for a sample outside the lattice, a
	///         motion-compensated shot that moves between cameras or whose
	///         region cannot be followed, a restored frame without both
	///         neighbours, or a mask that cannot be read or has another
	///         size than the frame (the message names the file).
	core::Result<cv::Mat> renderFrame(const Shot &shot, int frame);

	/// \brief Samples rendered so far (all frames).
	std::size_t samplesRendered() const { return samples_; }

private:
	/// The region's points at each node of one camera (NaN where lost).
	struct RegionTrack {
		std::string key; ///< The shot's camera and region it was made for.
		std::size_t camera = 0;
		std::size_t firstFrame = 0; ///< Frame of points.front().
		std::vector<std::vector<cv::Point2f>> points;
	};

	core::Result<cv::Mat> renderSample(const core::LatticeSample &sample);
	core::Result<cv::Mat> restoreFrame(const Shot &shot);
	core::Result<void> trackRegion(const Shot &shot);
	/// Where the region's points are at time \p t (lost points NaN).
	std::vector<cv::Point2f> regionPointsAt(double t) const;
	/// The transform taking the region at its anchor to time \p t.
	core::Result<cv::Matx23d> regionMotion(const Shot &shot, double t) const;

	Interpolator &interpolator_;
	const core::Lattice &lattice_;
	const core::LatticeFields &fields_;
	bool solveMissing_;
	RenderOptions options_;
	std::filesystem::path shotFolder_;
	std::vector<std::size_t> inputNodes_; ///< The nodes of the interpolator's input.
	std::optional<RegionTrack> track_;
	std::size_t samples_ = 0;
};

/// \brief \p frame (CV_32FC3 in [0, 255]) rounded to CV_8UC3.
cv::Mat toBgr8(const cv::Mat &frame);

} // namespace timeslice::effects
