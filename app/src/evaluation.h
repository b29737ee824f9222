// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The evaluation protocol of the data sets (see the data folder's README):
// which image pairs to interpolate, at which positions, against which
// ground truth, and the peers measured in the same run.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::app {

/// One held-out image: position t between A (0) and B (1) and its truth.
struct HeldOut {
	double t = 0.5;
	std::filesystem::path truth;
};

/// One pair of key images and the images held out between them.
struct EvalCase {
	std::string name;
	std::filesystem::path a, b;
	std::vector<HeldOut> heldOut;
};

/// A named set of cases.
struct EvalSet {
	std::string name;
	std::string description;
	std::vector<EvalCase> cases;
	/// What the protocol changed about the set (cases skipped and why).
	std::vector<std::string> notes;
};

/// Every set the protocol knows that exists under \p root. Ring sets keep
/// only the views halfway between their key views (by the ring's angles
/// file) unless \p unevenViews; a malformed angles file is an error.
core::Result<std::vector<EvalSet>> discoverSets(const std::filesystem::path &root,
                                                bool unevenViews = false);

/// Names of all sets the protocol knows, whether present or not.
std::vector<std::string> knownSetNames();

/// A peer interpolator (blend, a flow peer, minterpolate) or a solver preset rendered
/// through the CPU renderer. prepare() solves a pair once, render() makes an
/// image at t from what prepare() computed.
class Method
{
public:
	virtual ~Method() = default;
	virtual std::string name() const = 0;
	virtual core::Result<void> prepare(const cv::Mat &a, const cv::Mat &b) = 0;
	virtual core::Result<cv::Mat> render(double t) = 0;
};

/// Builds a method by name: blend, dis, farneback, deepflow, tvl1 (each
/// also as NAME-oneway), minterpolate (with libavfilter), perceptual,
/// hybrid, flow.
/// \p set holds name=value solver options applied to the solver presets.
core::Result<std::unique_ptr<Method>> makeMethod(const std::string &name,
                                                 const std::vector<std::string> &set = {});

/// The methods eval runs by default, peers first (makeMethod() also
/// accepts the -oneway flow peers).
std::vector<std::string> knownMethodNames();

} // namespace timeslice::app
