// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/cpu_renderer.h"

namespace timeslice::effects {

core::Validation RenderOptions::validate() const
{
	core::Validation v;
	if (connectednessRadius < 1 || connectednessRadius > 16) {
		v.validity = core::Validity::Invalid;
		v.message += "connectednessRadius must be in [1, 16]; ";
	}
	if (!(minConnectedness >= 0.0f && minConnectedness <= 1.0f)) {
		v.validity = core::Validity::Invalid;
		v.message += "minConnectedness must be in [0, 1]; ";
	}
	if (!(featherThreshold > 0.0f)) {
		v.validity = core::Validity::Invalid;
		v.message += "featherThreshold must be > 0; ";
	}
	if (!(invalidConfidence >= 0.0f && invalidConfidence <= 1.0f)) {
		v.validity = core::Validity::Invalid;
		v.message += "invalidConfidence must be in [0, 1]; ";
	}
	return v;
}

} // namespace timeslice::effects
