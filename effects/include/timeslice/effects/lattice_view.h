// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Virtual views of a take's lattice: the images of a lattice sample and the
// fields between them, blended by the multi-image renderer of chapter 5.
#pragma once

#include <opencv2/core.hpp>

#include "timeslice/core/lattice.h"
#include "timeslice/core/lattice_fields.h"
#include "timeslice/core/result.h"
#include "timeslice/effects/interpolation.h"
#include "timeslice/effects/interpolator.h"

namespace timeslice::effects {

/// \brief The BlendInput of \p sample: its nodes' images and the fields
/// between every two of them (loaded from the cache, or solved when
/// \p solveMissing), each image's confidence the lowest its fields give it
/// (a pixel invalid in any of its fields gets RenderOptions::invalidConfidence,
/// a NaN motion zero motion and zero confidence, as in pairInput()).
/// \retval As LatticeFields::image() and LatticeFields::fields().
core::Result<BlendInput> sampleInput(const core::LatticeFields &fields,
                                     const core::LatticeSample &sample, bool solveMissing,
                                     const RenderOptions &options = {});

/// \brief The virtual view at \p sample rendered by \p interpolator
/// (sampleInput() set as its input, rendered at the sample's weights). A
/// sample of one node is that node's image, unchanged.
/// \retval As sampleInput() and Interpolator::render().
core::Result<cv::Mat> renderSample(Interpolator &interpolator, const core::LatticeFields &fields,
                                   const core::LatticeSample &sample, bool solveMissing,
                                   const RenderOptions &options = {});

/// \brief The peer of renderSample() without correspondence: the sample's
/// images averaged with its weights (cross-fading, no motion).
/// \retval As LatticeFields::image().
core::Result<cv::Mat> blendSample(const core::LatticeFields &fields,
                                  const core::LatticeSample &sample);

} // namespace timeslice::effects
