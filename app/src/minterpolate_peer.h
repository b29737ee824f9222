// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// FFmpeg's minterpolate as an evaluation peer; built where libavfilter is.
#pragma once

#include <memory>

#include "evaluation.h"

namespace timeslice::app {

/// libavfilter's minterpolate with the protocol's settings (mi_mode=mci,
/// mc_mode=aobmc, me_mode=bidir, vsbmc=1); renders t = i / n, n <= 12.
std::unique_ptr<Method> makeMinterpolatePeer();

} // namespace timeslice::app
