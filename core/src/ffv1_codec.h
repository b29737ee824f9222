// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// FFV1 through libavcodec for the take's frame store: one intra-only packet
// per frame, so every packet decodes on its own (see take.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "timeslice/core/result.h"
#include "timeslice/core/take.h"

namespace timeslice::core::internal {

/// \brief Whether this build has libavcodec's FFV1 (TS_HAVE_FFMPEG).
bool ffv1Available();

/// \brief Encodes frames of one camera to FFV1 packets, one independent
/// (key) packet per frame. \context One thread at a time.
class Ffv1Encoder
{
public:
	/// \brief Opens an encoder for \p format frames of \p width x \p height.
	/// \retval ErrorCode::Unsupported No FFmpeg in this build.
	/// \retval ErrorCode::InvalidArgument \p options are outside what the
	///         frame store supports (the message says which).
	static Result<std::unique_ptr<Ffv1Encoder>> create(PixelFormat format, int width,
	                                                   int height, const Ffv1Options &options);
	~Ffv1Encoder();
	Ffv1Encoder(const Ffv1Encoder &) = delete;
	Ffv1Encoder &operator=(const Ffv1Encoder &) = delete;

	/// \brief Encodes one raw frame (frameBytes() bytes) into \p packet.
	/// \retval ErrorCode::InvalidData libavcodec refused the frame.
	Result<void> encode(const std::uint8_t *data, std::vector<std::uint8_t> &packet);

private:
	struct Impl;
	explicit Ffv1Encoder(std::unique_ptr<Impl> impl);
	std::unique_ptr<Impl> impl_;
};

/// \brief Decodes one FFV1 packet of a \p format camera into \p out
/// (frameBytes() bytes, the raw layout of \p format).
/// \retval ErrorCode::Unsupported No FFmpeg in this build.
/// \retval ErrorCode::InvalidData The packet does not decode to a frame of
///         that format and size.
Result<void> ffv1Decode(PixelFormat format, int width, int height, const std::uint8_t *packet,
                        std::size_t size, std::uint8_t *out);

} // namespace timeslice::core::internal
