// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The V4L2 backend's device interface: the few operations of a V4L2
// capture device the backend uses (format, frame rate, mmap buffers,
// streaming), so the backend can be tested against a fake device and run
// against /dev/video* through the real, ioctl-based implementation.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "timeslice/capture/source.h"

namespace timeslice::capture {

/// \brief A four-character code as V4L2 writes it (v4l2_fourcc).
constexpr std::uint32_t fourcc(char a, char b, char c, char d)
{
	return static_cast<std::uint32_t>(a) | (static_cast<std::uint32_t>(b) << 8) |
	       (static_cast<std::uint32_t>(c) << 16) | (static_cast<std::uint32_t>(d) << 24);
}
inline constexpr std::uint32_t kFourccYuyv = fourcc('Y', 'U', 'Y', 'V');
inline constexpr std::uint32_t kFourccMjpeg = fourcc('M', 'J', 'P', 'G');

/// \brief The format a device agreed to.
struct V4l2Format {
	std::uint32_t fourcc = 0;
	int width = 0;
	int height = 0;
	std::uint32_t bytesPerLine = 0; ///< Row stride of packed formats (YUYV).
};

/// \brief One filled buffer, borrowed until V4l2Device::requeue(index).
struct V4l2Buffer {
	int index = 0;
	const std::uint8_t *data = nullptr;
	std::size_t bytesUsed = 0;
	std::uint32_t sequence = 0; ///< The driver's 32-bit frame counter.
	std::int64_t timestampNs =
	        0; ///< The buffer's timestamp (CLOCK_MONOTONIC for most drivers).
	bool error = false; ///< V4L2_BUF_FLAG_ERROR: the data may be corrupt.
};

/// \brief The operations of a V4L2 capture device.
/// \context One thread at a time.
class V4l2Device
{
public:
	virtual ~V4l2Device() = default;
	/// \brief Driver and card name, for messages.
	virtual std::string describe() const = 0;
	/// \brief The pixel formats it can stream (fourccs).
	virtual Result<std::vector<std::uint32_t>> formats() = 0;
	/// \brief Asks for \p fourcc at \p width x \p height; returns what was set.
	virtual Result<V4l2Format> setFormat(std::uint32_t fourcc, int width, int height) = 0;
	/// \brief Asks for \p rate frames per second; returns the rate set.
	virtual Result<double> setFrameRate(double rate) = 0;
	/// \brief Allocates and maps \p count buffers and queues them all.
	virtual Result<void> allocateBuffers(int count) = 0;
	virtual Result<void> streamOn() = 0;
	virtual Result<void> streamOff() = 0;
	/// \brief The next filled buffer, or nullopt after \p timeoutMs.
	virtual Result<std::optional<V4l2Buffer>> dequeue(int timeoutMs) = 0;
	/// \brief Gives buffer \p index back to the driver.
	virtual Result<void> requeue(int index) = 0;
};

/// \brief Opens the V4L2 device node \p path (e.g. /dev/video0).
/// \retval ErrorCode::NotFound It does not exist.
/// \retval ErrorCode::InvalidArgument It is not a streaming capture device.
/// \retval ErrorCode::IoError It cannot be opened; the message has the system's reason.
Result<std::unique_ptr<V4l2Device>> openV4l2Device(const std::string &path);

/// \brief A Source over \p device configured by \p config: YUYV preferred,
/// else MJPEG, decoded to config.format; buffer timestamps and sequence
/// numbers are the frames' device timestamps and sequence numbers.
/// Options: buffers (default 4), timeout_ms (default 2000: no frame for so
/// long and the camera is lost), fourcc (YUYV or MJPG: force one).
/// \retval ErrorCode::InvalidArgument The device cannot deliver the size,
///         or no format it offers can be decoded.
Result<std::unique_ptr<Source>> makeV4l2Source(const CameraConfig &config,
                                               std::unique_ptr<V4l2Device> device);

} // namespace timeslice::capture
