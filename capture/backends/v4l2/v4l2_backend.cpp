// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The "v4l2" backend: USB and other V4L2 cameras through mmap streaming.
// device is the node (/dev/video0). YUYV and MJPEG are decoded to the rig's
// pixel format; the buffers' own timestamps and sequence numbers are used.
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <system_error>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "convert.h"
#include "frame_pool.h"
#include "timeslice/capture/v4l2_device.h"

namespace timeslice::capture {

namespace {

std::string errnoText(int err)
{
	return std::system_category().message(err);
}

std::string fourccText(std::uint32_t f)
{
	std::string s;
	for (int i = 0; i < 4; ++i)
		s += static_cast<char>((f >> (8 * i)) & 0xff);
	return s;
}

/// An owned file descriptor.
class UniqueFd
{
public:
	UniqueFd() = default;
	explicit UniqueFd(int fd) : fd_(fd) {}
	UniqueFd(UniqueFd &&o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
	UniqueFd &operator=(UniqueFd &&o) noexcept
	{
		if (this != &o) {
			reset();
			fd_ = std::exchange(o.fd_, -1);
		}
		return *this;
	}
	~UniqueFd() { reset(); }
	int get() const { return fd_; }
	void reset()
	{
		if (fd_ >= 0)
			::close(fd_);
		fd_ = -1;
	}

private:
	int fd_ = -1;
};

/// One mmap'ed V4L2 buffer.
class MappedBuffer
{
public:
	MappedBuffer(void *data, std::size_t length) : data_(data), length_(length) {}
	MappedBuffer(MappedBuffer &&o) noexcept
	    : data_(std::exchange(o.data_, nullptr)), length_(o.length_)
	{}
	MappedBuffer &operator=(MappedBuffer &&) = delete;
	~MappedBuffer()
	{
		if (data_)
			::munmap(data_, length_);
	}
	const std::uint8_t *data() const { return static_cast<const std::uint8_t *>(data_); }

private:
	void *data_;
	std::size_t length_;
};

int xioctl(int fd, unsigned long request, void *arg)
{
	int r;
	do
		r = ::ioctl(fd, request, arg);
	while (r < 0 && errno == EINTR);
	return r;
}

class RealV4l2Device final : public V4l2Device
{
public:
	RealV4l2Device(UniqueFd fd, std::string path, std::string name)
	    : fd_(std::move(fd)), path_(std::move(path)), name_(std::move(name))
	{}
	~RealV4l2Device() override
	{
		if (streaming_) {
			int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			xioctl(fd_.get(), VIDIOC_STREAMOFF, &type);
		}
		buffers_.clear();
	}

	std::string describe() const override { return path_ + " (" + name_ + ")"; }

	Result<std::vector<std::uint32_t>> formats() override
	{
		std::vector<std::uint32_t> out;
		for (std::uint32_t i = 0;; ++i) {
			v4l2_fmtdesc d {};
			d.index = i;
			d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			if (xioctl(fd_.get(), VIDIOC_ENUM_FMT, &d) < 0)
				break;
			out.push_back(d.pixelformat);
		}
		return out;
	}

	Result<V4l2Format> setFormat(std::uint32_t f, int width, int height) override
	{
		v4l2_format fmt {};
		fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		fmt.fmt.pix.pixelformat = f;
		fmt.fmt.pix.width = static_cast<std::uint32_t>(width);
		fmt.fmt.pix.height = static_cast<std::uint32_t>(height);
		fmt.fmt.pix.field = V4L2_FIELD_NONE;
		if (xioctl(fd_.get(), VIDIOC_S_FMT, &fmt) < 0)
			return fail("VIDIOC_S_FMT " + fourccText(f));
		return V4l2Format { fmt.fmt.pix.pixelformat, static_cast<int>(fmt.fmt.pix.width),
			            static_cast<int>(fmt.fmt.pix.height),
			            fmt.fmt.pix.bytesperline };
	}

	Result<double> setFrameRate(double rate) override
	{
		v4l2_streamparm p {};
		p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		p.parm.capture.timeperframe.numerator = 1000;
		p.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(rate * 1000);
		if (xioctl(fd_.get(), VIDIOC_S_PARM, &p) < 0)
			return fail("VIDIOC_S_PARM");
		const auto &t = p.parm.capture.timeperframe;
		return t.numerator ? static_cast<double>(t.denominator) / t.numerator : rate;
	}

	Result<void> allocateBuffers(int count) override
	{
		v4l2_requestbuffers req {};
		req.count = static_cast<std::uint32_t>(count);
		req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		req.memory = V4L2_MEMORY_MMAP;
		if (xioctl(fd_.get(), VIDIOC_REQBUFS, &req) < 0)
			return fail("VIDIOC_REQBUFS");
		for (std::uint32_t i = 0; i < req.count; ++i) {
			v4l2_buffer b {};
			b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			b.memory = V4L2_MEMORY_MMAP;
			b.index = i;
			if (xioctl(fd_.get(), VIDIOC_QUERYBUF, &b) < 0)
				return fail("VIDIOC_QUERYBUF");
			void *p = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED,
			                 fd_.get(), b.m.offset);
			if (p == MAP_FAILED)
				return fail("mmap");
			buffers_.emplace_back(p, b.length);
			if (xioctl(fd_.get(), VIDIOC_QBUF, &b) < 0)
				return fail("VIDIOC_QBUF");
		}
		return {};
	}

	Result<void> streamOn() override
	{
		int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(fd_.get(), VIDIOC_STREAMON, &type) < 0)
			return fail("VIDIOC_STREAMON");
		streaming_ = true;
		return {};
	}

	Result<void> streamOff() override
	{
		int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (streaming_ && xioctl(fd_.get(), VIDIOC_STREAMOFF, &type) < 0)
			return fail("VIDIOC_STREAMOFF");
		streaming_ = false;
		return {};
	}

	Result<std::optional<V4l2Buffer>> dequeue(int timeoutMs) override
	{
		pollfd p { fd_.get(), POLLIN, 0 };
		const int r = ::poll(&p, 1, timeoutMs);
		if (r < 0 && errno != EINTR)
			return fail("poll");
		if (r <= 0)
			return std::optional<V4l2Buffer> {};
		v4l2_buffer b {};
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		if (xioctl(fd_.get(), VIDIOC_DQBUF, &b) < 0) {
			if (errno == EAGAIN)
				return std::optional<V4l2Buffer> {};
			return fail("VIDIOC_DQBUF");
		}
		V4l2Buffer out;
		out.index = static_cast<int>(b.index);
		out.data = buffers_[b.index].data();
		out.bytesUsed = b.bytesused;
		out.sequence = b.sequence;
		out.timestampNs = static_cast<std::int64_t>(b.timestamp.tv_sec) * 1'000'000'000 +
		                  static_cast<std::int64_t>(b.timestamp.tv_usec) * 1000;
		out.error = (b.flags & V4L2_BUF_FLAG_ERROR) != 0;
		return std::optional<V4l2Buffer>(out);
	}

	Result<void> requeue(int index) override
	{
		v4l2_buffer b {};
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		b.index = static_cast<std::uint32_t>(index);
		if (xioctl(fd_.get(), VIDIOC_QBUF, &b) < 0)
			return fail("VIDIOC_QBUF");
		return {};
	}

private:
	std::unexpected<core::Error> fail(const std::string &what) const
	{
		return core::makeError(ErrorCode::IoError, describe() + ": " + what + " failed (" +
		                                                   errnoText(errno) + ")");
	}

	UniqueFd fd_;
	std::string path_;
	std::string name_;
	std::vector<MappedBuffer> buffers_;
	bool streaming_ = false;
};

class V4l2Source final : public Source
{
public:
	V4l2Source(CameraConfig config, std::unique_ptr<V4l2Device> device, V4l2Format format,
	           int buffers, int timeoutMs)
	    : config_(std::move(config)), device_(std::move(device)), format_(format),
	      buffers_(buffers), timeoutMs_(timeoutMs),
	      pool_(std::make_shared<FramePool>(
	              core::frameBytes(config_.format, config_.width, config_.height)))
	{}
	~V4l2Source() override
	{
		stop();
		if (streaming_)
			(void)device_->streamOff();
	}

	const CameraConfig &config() const override { return config_; }
	Capabilities capabilities() const override
	{
		Capabilities caps;
		caps.formats = { PixelFormat::Bgr8, PixelFormat::Mono8, PixelFormat::BayerRggb8 };
		caps.minSize = caps.maxSize = cv::Size(format_.width, format_.height);
		caps.deviceTimestamps = true;
		return caps;
	}

	Result<void> start() override
	{
		if (auto ok = device_->allocateBuffers(buffers_); !ok)
			return ok;
		if (auto ok = device_->streamOn(); !ok)
			return ok;
		streaming_ = true;
		stopped_ = false;
		return {};
	}

	void stop() override { stopped_ = true; }

	Result<FramePtr> next() override
	{
		int waited = 0;
		for (;;) {
			if (stopped_ || !streaming_)
				return core::makeError(ErrorCode::Cancelled,
				                       "camera '" + config_.id +
				                               "' is not streaming");
			constexpr int slice = 100; // ms: stop() takes effect this quickly
			auto buffer = device_->dequeue(slice);
			if (!buffer)
				return core::makeError(ErrorCode::IoError,
				                       "camera '" + config_.id +
				                               "': " + buffer.error().message);
			if (!*buffer) {
				waited += slice;
				if (waited >= timeoutMs_)
					return core::makeError(
					        ErrorCode::IoError,
					        "camera '" + config_.id + "': no frame from " +
					                device_->describe() + " for " +
					                std::to_string(waited) +
					                " ms (device lost)");
				continue;
			}
			const V4l2Buffer b = **buffer;
			const std::int64_t hostNs = hostNowNs();
			Result<FramePtr> frame =
			        b.error ? Result<FramePtr>(FramePtr {}) : decode(b, hostNs);
			if (auto ok = device_->requeue(b.index); !ok)
				return core::makeError(ErrorCode::IoError,
				                       "camera '" + config_.id +
				                               "': " + ok.error().message);
			if (!frame)
				return frame;
			if (*frame)
				return frame;
			waited = 0; // a corrupt buffer: its number shows up as a gap
		}
	}

private:
	std::uint64_t extend(std::uint32_t sequence)
	{
		if (!haveLast_) {
			haveLast_ = true;
			extended_ = sequence;
		} else {
			extended_ += static_cast<std::uint32_t>(sequence - last_); // modulo 2^32
		}
		last_ = sequence;
		return extended_;
	}

	Result<FramePtr> decode(const V4l2Buffer &b, std::int64_t hostNs)
	{
		cv::Mat bgr;
		if (format_.fourcc == kFourccYuyv) {
			const std::size_t stride =
			        format_.bytesPerLine ? format_.bytesPerLine
			                             : static_cast<std::size_t>(format_.width) * 2;
			if (b.bytesUsed < stride * static_cast<std::size_t>(format_.height))
				return core::makeError(
				        ErrorCode::IoError,
				        "camera '" + config_.id + "': short YUYV frame (" +
				                std::to_string(b.bytesUsed) + " bytes)");
			const cv::Mat yuyv(format_.height, format_.width, CV_8UC2,
			                   const_cast<std::uint8_t *>(b.data), stride);
			cv::cvtColor(yuyv, bgr, cv::COLOR_YUV2BGR_YUYV);
		} else {
			const cv::Mat jpeg(1, static_cast<int>(b.bytesUsed), CV_8UC1,
			                   const_cast<std::uint8_t *>(b.data));
			bgr = cv::imdecode(jpeg, cv::IMREAD_COLOR);
			if (bgr.empty() || bgr.cols != config_.width || bgr.rows != config_.height)
				return core::makeError(ErrorCode::IoError,
				                       "camera '" + config_.id +
				                               "': undecodable MJPEG frame " +
				                               std::to_string(b.sequence));
		}
		auto frame = pool_->acquire();
		internal::convertFromBgr(bgr, config_.format, frame->data.data());
		frame->format = config_.format;
		frame->width = config_.width;
		frame->height = config_.height;
		frame->sequence = extend(b.sequence);
		frame->deviceNs = b.timestampNs;
		frame->hostNs = hostNs;
		return FramePtr(std::move(frame));
	}

	CameraConfig config_;
	std::unique_ptr<V4l2Device> device_;
	V4l2Format format_;
	int buffers_;
	int timeoutMs_;
	std::shared_ptr<FramePool> pool_;
	bool streaming_ = false;
	std::atomic<bool> stopped_ { true };
	bool haveLast_ = false;
	std::uint32_t last_ = 0;
	std::uint64_t extended_ = 0;
};

class V4l2Backend final : public Backend
{
public:
	std::string_view name() const override { return "v4l2"; }

	Result<std::vector<DeviceInfo>> enumerate() override
	{
		std::vector<DeviceInfo> devices;
		std::error_code ec;
		for (const auto &entry : std::filesystem::directory_iterator("/dev", ec)) {
			const std::string name = entry.path().filename().string();
			if (!name.starts_with("video"))
				continue;
			auto device = openV4l2Device(entry.path().string());
			if (!device)
				continue; // metadata nodes and busy devices are not cameras to
				          // offer
			DeviceInfo d;
			d.backend = "v4l2";
			d.device = entry.path().string();
			d.description = (*device)->describe();
			if (auto formats = (*device)->formats()) {
				for (auto f : *formats)
					d.description += " " + fourccText(f);
				d.capabilities.formats = { PixelFormat::Bgr8, PixelFormat::Mono8,
					                   PixelFormat::BayerRggb8 };
			}
			d.capabilities.deviceTimestamps = true;
			devices.push_back(std::move(d));
		}
		std::sort(devices.begin(), devices.end(),
		          [](const DeviceInfo &a, const DeviceInfo &b) {
			          return a.device < b.device;
		          });
		return devices;
	}

	bool supports(std::string_view feature) const override
	{
		return feature == "device-timestamps" || feature == "enumerate";
	}

	Result<std::unique_ptr<Source>> open(const CameraConfig &config) override
	{
		auto device = openV4l2Device(config.device);
		if (!device)
			return core::makeError(device.error().code,
			                       config.locate("device").prefix() + "camera '" +
			                               config.id + "': " + device.error().message);
		return makeV4l2Source(config, std::move(*device));
	}
};

} // namespace

Result<std::unique_ptr<V4l2Device>> openV4l2Device(const std::string &path)
{
	struct stat st {
	};
	if (path.empty() || ::stat(path.c_str(), &st) != 0)
		return core::makeError(ErrorCode::NotFound,
		                       (path.empty() ? std::string("(no device)") : path) +
		                               ": no such V4L2 device");
	UniqueFd fd(::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC));
	if (fd.get() < 0)
		return core::makeError(ErrorCode::IoError,
		                       path + ": cannot open (" + errnoText(errno) + ")");
	v4l2_capability cap {};
	if (xioctl(fd.get(), VIDIOC_QUERYCAP, &cap) < 0)
		return core::makeError(ErrorCode::InvalidArgument,
		                       path + ": not a V4L2 device (" + errnoText(errno) + ")");
	const std::uint32_t caps =
	        (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
	if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING))
		return core::makeError(ErrorCode::InvalidArgument,
		                       path + ": not a streaming video capture device");
	return std::unique_ptr<V4l2Device>(std::make_unique<RealV4l2Device>(
	        std::move(fd), path, reinterpret_cast<const char *>(cap.card)));
}

Result<std::unique_ptr<Source>> makeV4l2Source(const CameraConfig &config,
                                               std::unique_ptr<V4l2Device> device)
{
	const std::string who = config.locate("device").prefix() + "camera '" + config.id + "' (" +
	                        device->describe() + "): ";
	double buffers = 4, timeoutMs = 2000;
	std::uint32_t forced = 0;
	for (const auto &[key, value] : config.options) {
		if (key == "fourcc") {
			if (value != "YUYV" && value != "MJPG")
				return core::makeError(ErrorCode::InvalidArgument,
				                       who + "fourcc must be YUYV or MJPG, not " +
				                               value);
			forced = value == "YUYV" ? kFourccYuyv : kFourccMjpeg;
		} else if (key != "buffers" && key != "timeout_ms") {
			return core::makeError(ErrorCode::InvalidArgument,
			                       config.locate("options." + key).prefix() +
			                               "camera '" + config.id +
			                               "': unknown v4l2 option '" + key +
			                               "' (known: buffers, fourcc, timeout_ms)");
		}
	}
	if (auto v = config.numberOption("buffers", buffers); v && *v >= 2 && *v <= 32)
		buffers = *v;
	else
		return core::makeError(ErrorCode::InvalidArgument, who + "buffers must be 2..32");
	if (auto v = config.numberOption("timeout_ms", timeoutMs); v && *v >= 100)
		timeoutMs = *v;
	else
		return core::makeError(ErrorCode::InvalidArgument,
		                       who + "timeout_ms must be >= 100");
	auto formats = device->formats();
	if (!formats)
		return std::unexpected(formats.error());
	std::uint32_t chosen = 0;
	for (std::uint32_t want : { kFourccYuyv, kFourccMjpeg })
		if ((!forced || want == forced) &&
		    std::find(formats->begin(), formats->end(), want) != formats->end()) {
			chosen = want;
			break;
		}
	if (!chosen) {
		std::string offered;
		for (auto f : *formats)
			offered += (offered.empty() ? "" : " ") + fourccText(f);
		return core::makeError(
		        ErrorCode::InvalidArgument,
		        who +
		                "offers no format this backend decodes (YUYV, MJPG); "
		                "it offers: " +
		                (offered.empty() ? std::string("none") : offered));
	}
	auto set = device->setFormat(chosen, config.width, config.height);
	if (!set)
		return std::unexpected(set.error());
	if (set->fourcc != chosen || set->width != config.width || set->height != config.height)
		return core::makeError(
		        ErrorCode::InvalidArgument,
		        who + "asked for " + fourccText(chosen) + " " +
		                std::to_string(config.width) + "x" + std::to_string(config.height) +
		                ", the device set " + fourccText(set->fourcc) + " " +
		                std::to_string(set->width) + "x" + std::to_string(set->height));
	if (auto rate = device->setFrameRate(config.rate); !rate)
		return std::unexpected(rate.error());
	return std::unique_ptr<Source>(std::make_unique<V4l2Source>(config, std::move(device), *set,
	                                                            static_cast<int>(buffers),
	                                                            static_cast<int>(timeoutMs)));
}

} // namespace timeslice::capture

TS_REGISTER_BACKEND(timeslice::capture::V4l2Backend, v4l2)
