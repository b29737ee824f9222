// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The "libcamera" backend: cameras the libcamera stack manages (CSI sensors
// on embedded boards, UVC through its simple pipeline). device is the
// camera's libcamera id (see `timeslice cameras --backend libcamera`).
// Frames are requested as R8 (mono8), RG24 (libcamera's RGB888, B-G-R in
// memory: bgr8) or SRGGB8 (bayer_rggb8); buffer metadata gives the sequence
// number and the timestamp (ns, CLOCK_MONOTONIC, start of exposure).
//
// libcamera allows one CameraManager per process at a time: the backend
// shares one, alive while any enumeration or source uses it. Its log is
// limited to errors unless LIBCAMERA_LOG_LEVELS says otherwise.
//
// Options: buffers (default 4), timeout_ms (default 2000: no frame for so
// long and the camera is lost).
#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <mutex>

#include <sys/mman.h>

#include <libcamera/libcamera.h>

#include "frame_pool.h"
#include "timeslice/capture/source.h"

namespace timeslice::capture {

namespace {

namespace lc = libcamera;

/// The process's CameraManager, started; shared while anyone holds it.
Result<std::shared_ptr<lc::CameraManager>> cameraManager()
{
	static std::mutex mutex;
	static std::weak_ptr<lc::CameraManager> current;
	const std::lock_guard lock(mutex);
	if (auto alive = current.lock())
		return alive;
	// libcamera reads its log levels from the environment when its logger
	// starts (logSetLevel() reaches only categories that exist already):
	// errors only, unless the user chose otherwise.
	::setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);
	auto manager = std::shared_ptr<lc::CameraManager>(new lc::CameraManager(),
	                                                  [](lc::CameraManager *m) {
		                                                  m->stop();
		                                                  delete m;
	                                                  });
	if (const int r = manager->start(); r < 0)
		return core::makeError(ErrorCode::IoError,
		                       "libcamera: the camera manager did not start (error " +
		                               std::to_string(-r) + ")");
	current = manager;
	return manager;
}

lc::PixelFormat lcFormat(PixelFormat f)
{
	switch (f) {
	case PixelFormat::Mono8:
		return lc::formats::R8;
	case PixelFormat::Bgr8:
		return lc::formats::RGB888; // DRM RG24: blue first in memory
	case PixelFormat::BayerRggb8:
		return lc::formats::SRGGB8;
	}
	return lc::formats::R8;
}

Capabilities capabilitiesOf(lc::Camera &camera)
{
	Capabilities caps;
	caps.deviceTimestamps = true;
	auto config = camera.generateConfiguration({ lc::StreamRole::VideoRecording });
	if (!config || config->empty())
		return caps;
	const lc::StreamFormats &formats = config->at(0).formats();
	for (PixelFormat f : { PixelFormat::Mono8, PixelFormat::Bgr8, PixelFormat::BayerRggb8 }) {
		const lc::SizeRange range = formats.range(lcFormat(f));
		if (range.max.width == 0)
			continue;
		caps.formats.push_back(f);
		caps.minSize = cv::Size(static_cast<int>(range.min.width),
		                        static_cast<int>(range.min.height));
		caps.maxSize = cv::Size(static_cast<int>(range.max.width),
		                        static_cast<int>(range.max.height));
	}
	return caps;
}

/// One mmap'ed plane of a libcamera buffer.
class MappedPlane
{
public:
	MappedPlane(void *base, std::size_t length, std::size_t offset)
	    : base_(base), length_(length), offset_(offset)
	{}
	MappedPlane(MappedPlane &&o) noexcept
	    : base_(std::exchange(o.base_, nullptr)), length_(o.length_), offset_(o.offset_)
	{}
	MappedPlane &operator=(MappedPlane &&) = delete;
	~MappedPlane()
	{
		if (base_)
			::munmap(base_, length_);
	}
	const std::uint8_t *data() const
	{
		return static_cast<const std::uint8_t *>(base_) + offset_;
	}

private:
	void *base_;
	std::size_t length_;
	std::size_t offset_;
};

class LibcameraSource final : public Source
{
public:
	LibcameraSource(CameraConfig config, std::shared_ptr<lc::CameraManager> manager,
	                std::shared_ptr<lc::Camera> camera, int buffers, int timeoutMs)
	    : config_(std::move(config)), manager_(std::move(manager)), camera_(std::move(camera)),
	      buffers_(buffers), timeoutMs_(timeoutMs),
	      pool_(std::make_shared<FramePool>(
	              core::frameBytes(config_.format, config_.width, config_.height)))
	{}

	~LibcameraSource() override
	{
		stop();
		if (started_)
			camera_->stop();
		camera_->requestCompleted.disconnect(this);
		camera_->disconnected.disconnect(this);
		requests_.clear();
		mapped_.clear();
		allocator_.reset();
		if (acquired_)
			camera_->release();
	}

	Result<void> configure()
	{
		if (camera_->acquire() < 0)
			return fail("is in use by another process");
		acquired_ = true;
		configuration_ = camera_->generateConfiguration({ lc::StreamRole::VideoRecording });
		if (!configuration_ || configuration_->empty())
			return fail("offers no video stream");
		lc::StreamConfiguration &stream = configuration_->at(0);
		stream.pixelFormat = lcFormat(config_.format);
		stream.size = lc::Size(static_cast<unsigned>(config_.width),
		                       static_cast<unsigned>(config_.height));
		stream.bufferCount = static_cast<unsigned>(buffers_);
		if (configuration_->validate() == lc::CameraConfiguration::Invalid ||
		    stream.pixelFormat != lcFormat(config_.format) ||
		    stream.size.width != static_cast<unsigned>(config_.width) ||
		    stream.size.height != static_cast<unsigned>(config_.height))
			return core::makeError(
			        ErrorCode::InvalidArgument,
			        who() + "cannot deliver " +
			                std::string(core::pixelFormatName(config_.format)) +
			                " at " + std::to_string(config_.width) + "x" +
			                std::to_string(config_.height) + " (it offers " +
			                stream.toString() + ")");
		if (camera_->configure(configuration_.get()) < 0)
			return fail("refused the configuration " + stream.toString());
		stride_ = stream.stride;
		stream_ = stream.stream();
		allocator_ = std::make_unique<lc::FrameBufferAllocator>(camera_);
		if (allocator_->allocate(stream_) < 0)
			return fail("cannot allocate buffers");
		for (const auto &buffer : allocator_->buffers(stream_)) {
			const auto &plane = buffer->planes()[0];
			const std::size_t length = plane.offset + plane.length;
			void *base =
			        ::mmap(nullptr, length, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
			if (base == MAP_FAILED)
				return fail("cannot map a buffer");
			mapped_.emplace(buffer.get(), MappedPlane(base, length, plane.offset));
			std::unique_ptr<lc::Request> request = camera_->createRequest();
			if (!request || request->addBuffer(stream_, buffer.get()) < 0)
				return fail("cannot create a request");
			requests_.push_back(std::move(request));
		}
		camera_->requestCompleted.connect(this, &LibcameraSource::onCompleted);
		camera_->disconnected.connect(this, &LibcameraSource::onDisconnected);
		return {};
	}

	const CameraConfig &config() const override { return config_; }
	Capabilities capabilities() const override { return capabilitiesOf(*camera_); }

	Result<void> start() override
	{
		if (camera_->start() < 0)
			return fail("did not start");
		started_ = true;
		stopped_ = false;
		for (auto &r : requests_)
			if (camera_->queueRequest(r.get()) < 0)
				return fail("refused a request");
		return {};
	}

	void stop() override
	{
		{
			const std::lock_guard lock(mutex_);
			stopped_ = true;
		}
		ready_.notify_all();
	}

	Result<FramePtr> next() override
	{
		for (;;) {
			lc::Request *request = nullptr;
			{
				std::unique_lock lock(mutex_);
				const bool got = ready_.wait_for(
				        lock, std::chrono::milliseconds(timeoutMs_), [&] {
					        return stopped_ || disconnected_ ||
					               !completed_.empty();
				        });
				if (stopped_)
					return core::makeError(ErrorCode::Cancelled,
					                       "camera '" + config_.id +
					                               "' stopped");
				if (disconnected_)
					return core::makeError(
					        ErrorCode::IoError,
					        who() + "was disconnected (device lost)");
				if (!got)
					return core::makeError(ErrorCode::IoError,
					                       who() + "no frame for " +
					                               std::to_string(timeoutMs_) +
					                               " ms (device lost)");
				request = completed_.front();
				completed_.pop_front();
			}
			Result<FramePtr> frame = FramePtr {};
			if (request->status() == lc::Request::RequestComplete)
				frame = convert(*request);
			request->reuse(lc::Request::ReuseBuffers);
			if (camera_->queueRequest(request) < 0)
				return fail("refused a request");
			if (!frame || *frame)
				return frame;
			// A cancelled or failed request: its sequence number shows as a gap.
		}
	}

private:
	std::string who() const
	{
		return "camera '" + config_.id + "' (libcamera " + config_.device + "): ";
	}
	std::unexpected<core::Error> fail(const std::string &what) const
	{
		return core::makeError(ErrorCode::IoError, who() + what);
	}

	void onCompleted(lc::Request *request)
	{
		{
			const std::lock_guard lock(mutex_);
			completed_.push_back(request);
		}
		ready_.notify_one();
	}

	void onDisconnected()
	{
		{
			const std::lock_guard lock(mutex_);
			disconnected_ = true;
		}
		ready_.notify_all();
	}

	Result<FramePtr> convert(lc::Request &request)
	{
		lc::FrameBuffer *buffer = request.findBuffer(stream_);
		if (!buffer)
			return FramePtr {};
		const lc::FrameMetadata &meta = buffer->metadata();
		if (meta.status != lc::FrameMetadata::FrameSuccess)
			return FramePtr {};
		const std::uint8_t *src = mapped_.at(buffer).data();
		auto frame = pool_->acquire();
		const std::size_t row = core::frameBytes(config_.format, config_.width, 1);
		for (int y = 0; y < config_.height; ++y)
			std::copy(src + static_cast<std::size_t>(y) * stride_,
			          src + static_cast<std::size_t>(y) * stride_ + row,
			          frame->data.begin() + static_cast<std::ptrdiff_t>(
			                                        row * static_cast<std::size_t>(y)));
		if (!haveLast_) {
			haveLast_ = true;
			sequence_ = meta.sequence;
		} else {
			sequence_ += static_cast<std::uint32_t>(meta.sequence - last_);
		}
		last_ = meta.sequence;
		frame->format = config_.format;
		frame->width = config_.width;
		frame->height = config_.height;
		frame->sequence = sequence_;
		frame->deviceNs = static_cast<std::int64_t>(meta.timestamp);
		frame->hostNs = hostNowNs();
		return FramePtr(std::move(frame));
	}

	CameraConfig config_;
	std::shared_ptr<lc::CameraManager> manager_;
	std::shared_ptr<lc::Camera> camera_;
	int buffers_;
	int timeoutMs_;
	std::shared_ptr<FramePool> pool_;
	std::unique_ptr<lc::CameraConfiguration> configuration_;
	std::unique_ptr<lc::FrameBufferAllocator> allocator_;
	lc::Stream *stream_ = nullptr;
	unsigned stride_ = 0;
	std::map<const lc::FrameBuffer *, MappedPlane> mapped_;
	std::vector<std::unique_ptr<lc::Request>> requests_;
	bool acquired_ = false;
	bool started_ = false;

	std::mutex mutex_;
	std::condition_variable ready_;
	std::deque<lc::Request *> completed_; // guarded by mutex_
	bool stopped_ = true; // guarded by mutex_
	bool disconnected_ = false; // guarded by mutex_

	bool haveLast_ = false;
	unsigned last_ = 0;
	std::uint64_t sequence_ = 0;
};

class LibcameraBackend final : public Backend
{
public:
	std::string_view name() const override { return "libcamera"; }

	Result<std::vector<DeviceInfo>> enumerate() override
	{
		auto manager = cameraManager();
		if (!manager)
			return std::unexpected(manager.error());
		std::vector<DeviceInfo> devices;
		for (const auto &camera : (*manager)->cameras()) {
			DeviceInfo d;
			d.backend = "libcamera";
			d.device = camera->id();
			const auto model = camera->properties().get(lc::properties::Model);
			d.description = model ? *model : camera->id();
			d.capabilities = capabilitiesOf(*camera);
			devices.push_back(std::move(d));
		}
		return devices;
	}

	bool supports(std::string_view feature) const override
	{
		return feature == "device-timestamps" || feature == "enumerate";
	}

	Result<std::unique_ptr<Source>> open(const CameraConfig &config) override
	{
		const std::string who =
		        config.locate("device").prefix() + "camera '" + config.id + "': ";
		double buffers = 4, timeoutMs = 2000;
		for (const auto &[key, value] : config.options)
			if (key != "buffers" && key != "timeout_ms")
				return core::makeError(
				        ErrorCode::InvalidArgument,
				        config.locate("options." + key).prefix() + "camera '" +
				                config.id + "': unknown libcamera option '" + key +
				                "' (known: buffers, timeout_ms)");
		if (auto v = config.numberOption("buffers", buffers); v && *v >= 1 && *v <= 32)
			buffers = *v;
		else
			return core::makeError(ErrorCode::InvalidArgument,
			                       who + "buffers must be 1..32");
		if (auto v = config.numberOption("timeout_ms", timeoutMs); v && *v >= 100)
			timeoutMs = *v;
		else
			return core::makeError(ErrorCode::InvalidArgument,
			                       who + "timeout_ms must be >= 100");
		auto manager = cameraManager();
		if (!manager)
			return core::makeError(manager.error().code, who + manager.error().message);
		std::shared_ptr<lc::Camera> camera = (*manager)->get(config.device);
		if (!camera) {
			std::string ids;
			for (const auto &c : (*manager)->cameras())
				ids += (ids.empty() ? "" : ", ") + c->id();
			return core::makeError(ErrorCode::NotFound,
			                       who + "libcamera has no camera '" + config.device +
			                               "' (" +
			                               ((*manager)->cameras().empty()
			                                        ? std::string("it found none")
			                                        : "it has: " + ids) +
			                               ")");
		}
		auto source = std::make_unique<LibcameraSource>(config, *manager, std::move(camera),
		                                                static_cast<int>(buffers),
		                                                static_cast<int>(timeoutMs));
		if (auto ok = source->configure(); !ok)
			return std::unexpected(ok.error());
		return std::unique_ptr<Source>(std::move(source));
	}
};

} // namespace

} // namespace timeslice::capture

TS_REGISTER_BACKEND(timeslice::capture::LibcameraBackend, libcamera)
