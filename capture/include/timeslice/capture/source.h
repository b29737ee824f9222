// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Cameras: the Source interface every backend implements, the frames it
// delivers, and the registry of backends by name.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"
#include "timeslice/core/take.h"

namespace timeslice::capture {

using core::Error;
using core::ErrorCode;
using core::PixelFormat;
using core::Result;

/// \brief Where a value came from in a rig file (1-based line and column;
/// 0 when the value was not read from a file).
struct SourceLocation {
	std::string file;
	int line = 0;
	int column = 0;

	/// \brief "file:line:col: " (or "file: " / "" when unknown), to prefix messages.
	std::string prefix() const;
};

/// \brief How one camera is to be opened and configured (one entry of a rig).
struct CameraConfig {
	std::string id; ///< Unique within a rig; names the camera's folder in a take.
	std::string backend; ///< Registered backend name ("virtual", "file", ...).
	std::string device; ///< Backend-specific: device node, address, path, scene name.
	PixelFormat format = PixelFormat::Bgr8;
	int width = 640; ///< Pixels.
	int height = 480; ///< Pixels.
	double rate = 30; ///< Frames per second requested.
	double position = 0; ///< Place along the rig: camera index (may be fractional).
	/// Second coordinate of a 2-D camera array (rig file "position: [x, y]").
	std::optional<double> positionY;
	std::optional<double> angleDeg; ///< Place on an arc rig in degrees, if given.
	/// Whether the rig file placed the camera ("position" or "angle_deg");
	/// otherwise position is its index and the order may be estimated.
	bool positionGiven = false;
	double exposureUs = 0; ///< Exposure time in microseconds; 0 = device default.
	double gain = 0; ///< Gain in dB; 0 = device default.
	/// Backend-specific settings (see each backend and rigs/README in README.md).
	std::map<std::string, std::string> options;

	SourceLocation where; ///< The camera's entry in its rig file.
	std::map<std::string, SourceLocation> fieldWhere; ///< Each key's value in the rig file.

	/// \brief Location of \p field's value, else of the camera entry.
	const SourceLocation &locate(std::string_view field) const;
	/// \brief options[key] parsed as a number, or \p fallback when absent.
	/// \retval ErrorCode::InvalidArgument Present but not a number; names the option.
	Result<double> numberOption(const std::string &key, double fallback) const;
};

/// \brief What a device can do.
struct Capabilities {
	std::vector<PixelFormat> formats; ///< Pixel formats it can deliver.
	cv::Size minSize { 1, 1 };
	cv::Size maxSize { 16384, 16384 };
	double minRate = 0; ///< Frames per second.
	double maxRate = 1000;
	bool exposure = false; ///< Exposure time can be set.
	bool gain = false; ///< Gain can be set.
	bool deviceTimestamps = false; ///< Frames carry the device's own clock.
	bool audio = false; ///< An audio track is kept for time alignment.
	/// Frames come at the device's pace and are lost when not taken in time
	/// (a camera). false: the source waits for its reader (a file read as fast
	/// as it decodes), so a recorder waits for queue space instead of
	/// dropping.
	bool live = true;
};

/// \brief One device a backend found.
struct DeviceInfo {
	std::string backend;
	std::string device; ///< What goes into a rig's "device:" to open it.
	std::string description;
	Capabilities capabilities;
};

/// \brief One delivered frame. Shared between the capture and writer
/// threads: pass FramePtr by value; the pixels are never changed after delivery.
struct Frame {
	PixelFormat format = PixelFormat::Bgr8;
	int width = 0;
	int height = 0;
	std::uint64_t sequence = 0; ///< Device frame counter, extended to 64 bits.
	std::int64_t deviceNs = 0; ///< Device clock, nanoseconds.
	std::int64_t hostNs = 0; ///< Host CLOCK_MONOTONIC at arrival, nanoseconds.
	std::vector<std::uint8_t> data; ///< frameBytes(format, width, height) bytes, rows packed.

	/// \brief A cv::Mat header over data (no copy).
	cv::Mat mat() const { return core::frameMat(format, width, height, data.data()); }
};
using FramePtr = std::shared_ptr<const Frame>;

/// \brief An audio track kept beside a camera's frames for time alignment
/// (a video file's sound, cross-correlated against other cameras' sound).
struct AudioTrack {
	int sampleRate = 0; ///< Samples per second per channel.
	int channels = 0;
	std::int64_t startNs = 0; ///< Time of the first sample on the frames' device clock.
	std::vector<float> samples; ///< Interleaved, in [-1, 1].
};

/// \brief An opened camera.
///
/// \context start(), next() and the destructor are called from one thread;
/// stop() may be called from any thread, and makes a blocked next() return.
class Source
{
public:
	virtual ~Source() = default;

	/// \brief The configuration it was opened with (as adjusted by the device).
	virtual const CameraConfig &config() const = 0;
	/// \brief What the device can do.
	virtual Capabilities capabilities() const = 0;
	/// \brief Starts streaming.
	/// \retval ErrorCode::IoError The device refused; the message is the device's.
	virtual Result<void> start() = 0;
	/// \brief Blocks until the next frame.
	/// \return The frame; nullptr at the end of a finite stream (a file).
	/// \retval ErrorCode::Cancelled stop() was called.
	/// \retval ErrorCode::IoError The device failed or went away (its message).
	virtual Result<FramePtr> next() = 0;
	/// \brief Stops streaming; idempotent.
	virtual void stop() = 0;
	/// \brief The device's audio track, where it has one (see Backend::supports("audio")).
	/// \retval ErrorCode::Unsupported The device has no sound.
	virtual Result<AudioTrack> audio()
	{
		return core::makeError(ErrorCode::Unsupported,
		                       "camera '" + config().id + "' has no audio track");
	}
};

/// \brief A camera backend: finds devices and opens them. Registered by
/// name with TS_REGISTER_BACKEND; each lives in capture/backends/<name>/.
class Backend
{
public:
	virtual ~Backend() = default;
	/// \brief The name rig files use.
	virtual std::string_view name() const = 0;
	/// \brief Whether this backend handles \p config (by default: its backend name).
	virtual bool match(const CameraConfig &config) const { return config.backend == name(); }
	/// \brief Devices present now (may be none).
	/// \retval ErrorCode::IoError The system could not be asked; the message says why.
	virtual Result<std::vector<DeviceInfo>> enumerate() = 0;
	/// \brief Whether the backend supports \p feature: "exposure", "gain",
	/// "device-timestamps", "audio", "ground-truth", "enumerate".
	virtual bool supports(std::string_view feature) const = 0;
	/// \brief Opens and configures the device of \p config (not started).
	/// \retval ErrorCode::NotFound The device does not exist.
	/// \retval ErrorCode::InvalidArgument The device cannot take the configuration.
	virtual Result<std::unique_ptr<Source>> open(const CameraConfig &config) = 0;
};

/// \brief Names of the backends built into this binary, in registry order.
std::vector<std::string> backendNames();

/// \brief A new instance of the backend called \p name.
/// \retval ErrorCode::NotFound Not built in; the message lists the built-in ones.
Result<std::unique_ptr<Backend>> createBackend(std::string_view name);

/// \brief Opens \p config through the first backend that matches it.
/// \retval ErrorCode::NotFound No backend matches; else what Backend::open() returns.
Result<std::unique_ptr<Source>> openSource(const CameraConfig &config);

/// \brief Host CLOCK_MONOTONIC in nanoseconds (the hostNs of every frame).
std::int64_t hostNowNs();

namespace internal {
/// \brief One registry entry (see TS_REGISTER_BACKEND).
struct BackendEntry {
	const char *name;
	std::unique_ptr<Backend> (*create)();
};
} // namespace internal

} // namespace timeslice::capture

/// \brief Registers backend class \p Class under the identifier \p name
/// (also its rig-file name, e.g. TS_REGISTER_BACKEND(VirtualBackend, virtual)).
///
/// The identifier, rather than a string, lets the build generate an explicit,
/// ordered table of the backends it compiled (capture/CMakeLists.txt): with
/// self-registering static objects a static library would silently drop every
/// backend nobody references.
#define TS_REGISTER_BACKEND(Class, name)                                                           \
	std::unique_ptr<::timeslice::capture::Backend> tsCreateBackend_##name()                    \
	{                                                                                          \
		return std::make_unique<Class>();                                                  \
	}
