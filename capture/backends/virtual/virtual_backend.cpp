// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The "virtual" backend: cameras looking at VirtualScene, delivering frames
// at their timestamps (paced) or as fast as they render (unpaced, for tests).
#include <chrono>
#include <condition_variable>
#include <mutex>

#include "frame_pool.h"
#include "timeslice/capture/source.h"
#include "timeslice/capture/virtual_scene.h"

namespace timeslice::capture {

namespace {

Capabilities virtualCapabilities()
{
	Capabilities caps;
	caps.formats = { PixelFormat::Bgr8, PixelFormat::Mono8, PixelFormat::BayerRggb8 };
	caps.minSize = cv::Size(16, 16);
	caps.maxSize = cv::Size(16384, 16384);
	caps.minRate = 0.001;
	caps.maxRate = 1000;
	caps.exposure = true;
	caps.gain = true;
	caps.deviceTimestamps = true;
	return caps;
}

class VirtualSource final : public Source
{
public:
	VirtualSource(CameraConfig config, VirtualCameraSettings settings, VirtualScene scene)
	    : config_(std::move(config)), settings_(std::move(settings)), scene_(std::move(scene)),
	      pool_(std::make_shared<FramePool>(
	              core::frameBytes(config_.format, config_.width, config_.height)))
	{}
	~VirtualSource() override { stop(); }

	const CameraConfig &config() const override { return config_; }
	Capabilities capabilities() const override { return virtualCapabilities(); }

	Result<void> start() override
	{
		const std::lock_guard lock(mutex_);
		started_ = true;
		stopped_ = false;
		epoch_ = std::chrono::steady_clock::now();
		return {};
	}

	Result<FramePtr> next() override
	{
		{
			std::unique_lock lock(mutex_);
			if (!started_ || stopped_)
				return core::makeError(ErrorCode::Cancelled,
				                       "camera '" + config_.id +
				                               "' is not streaming");
			if (settings_.failAfter > 0 && index_ >= settings_.failAfter)
				return core::makeError(
				        ErrorCode::IoError,
				        "camera '" + config_.id +
				                "': device lost (virtual failure after " +
				                std::to_string(settings_.failAfter) + " frames)");
			if (settings_.paced) {
				// Like a real camera, it does not wait for its host: frames
				// are exposed at their times and held in a few buffers (as
				// a driver's queue holds them). A frame whose buffer was
				// needed again before the host took it is lost: the
				// sequence numbers jump, and the recorder counts the gap.
				const auto now = std::chrono::steady_clock::now();
				while (dueAt(index_ + settings_.buffers) <= now &&
				       (settings_.failAfter == 0 ||
				        index_ + 1 < settings_.failAfter))
					++index_;
				if (wake_.wait_until(lock, dueAt(index_), [&] { return stopped_; }))
					return core::makeError(ErrorCode::Cancelled,
					                       "camera '" + config_.id +
					                               "' stopped");
			}
		}
		const std::uint64_t sequence = settings_.sequenceOf(index_);
		auto frame = pool_->acquire();
		frame->format = config_.format;
		frame->width = config_.width;
		frame->height = config_.height;
		frame->sequence = sequence;
		frame->deviceNs = settings_.timing.deviceNsOf(sequence);
		scene_.render(settings_.view, settings_.timing.timeOf(sequence), config_.format,
		              frame->data.data(), cache_);
		frame->hostNs = hostNowNs();
		++index_;
		return FramePtr(std::move(frame));
	}

	void stop() override
	{
		{
			const std::lock_guard lock(mutex_);
			stopped_ = true;
		}
		wake_.notify_all();
	}

private:
	/// When frame \p index is due on the host clock (frames due before
	/// start(), with negative offsets, are due at once).
	std::chrono::steady_clock::time_point dueAt(std::uint64_t index) const
	{
		const double t = settings_.timing.timeOf(settings_.sequenceOf(index));
		return epoch_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
		                        std::chrono::duration<double>(t));
	}

	CameraConfig config_;
	VirtualCameraSettings settings_;
	VirtualScene scene_;
	std::shared_ptr<FramePool> pool_;
	VirtualRenderCache cache_;
	std::uint64_t index_ = 0;
	std::mutex mutex_;
	std::condition_variable wake_;
	bool started_ = false;
	bool stopped_ = false;
	std::chrono::steady_clock::time_point epoch_;
};

class VirtualBackend final : public Backend
{
public:
	std::string_view name() const override { return "virtual"; }

	Result<std::vector<DeviceInfo>> enumerate() override
	{
		return std::vector<DeviceInfo> { DeviceInfo {
			"virtual", "scene",
			"procedural or photo-textured scene with moving, occluding panels "
			"(options: seed, objects, layout arc|line, step_deg, radius_m, "
			"spacing_m, start_offset_ms, jitter_us, paced, fail_after, skip_every, "
			"buffers, flash (onsets in ms, \"500, 1520.5\"), flash_ms, flash_gain, "
			"textures (image files for the background and the panels, "
			"\"a.jpg, b.jpg\", or opencv-doc: Debian's opencv-doc photos))",
			virtualCapabilities() } };
	}

	bool supports(std::string_view feature) const override
	{
		return feature == "exposure" || feature == "gain" ||
		       feature == "device-timestamps" || feature == "ground-truth" ||
		       feature == "enumerate";
	}

	Result<std::unique_ptr<Source>> open(const CameraConfig &config) override
	{
		if (!config.device.empty() && config.device != "scene")
			return core::makeError(ErrorCode::NotFound,
			                       config.locate("device").prefix() + "camera '" +
			                               config.id + "': virtual device '" +
			                               config.device +
			                               "' does not exist (the virtual backend has "
			                               "'scene')");
		auto settings = virtualSettings(config);
		if (!settings)
			return std::unexpected(settings.error());
		// The textures are loaded now, so a photo that does not decode
		// fails the opening, not the first frame.
		auto scene = virtualScene(config, settings->scene);
		if (!scene)
			return std::unexpected(scene.error());
		return std::unique_ptr<Source>(std::make_unique<VirtualSource>(
		        config, std::move(*settings), std::move(*scene)));
	}
};

} // namespace

} // namespace timeslice::capture

TS_REGISTER_BACKEND(timeslice::capture::VirtualBackend, virtual)
