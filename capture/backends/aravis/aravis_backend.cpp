// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The "aravis" backend: GigE Vision and USB3 Vision cameras through Aravis.
// device is what arv_camera_new() takes: an IP address ("127.0.0.1" for
// arv-fake-gv-camera-0.8 on loopback), a device id, or "Fake_1" for Aravis'
// in-process fake camera (its Fake interface is enabled for that name).
//
// GigE Vision frame ids are 16 bits and skip 0 when they wrap (65535 is
// followed by 1; Aravis' fakes start near 65400); they are extended to
// 64-bit sequence numbers here, so a wrap is not a gap and a real gap
// across the wrap is counted right.
//
// Options: timeout_ms (no frame for this long: the camera is lost; default
// the larger of 1000 ms and 10 frame intervals), buffers (stream buffers,
// default 16).
#include <arv.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>

#include "frame_pool.h"
#include "timeslice/capture/source.h"

namespace timeslice::capture {

namespace {

/// Takes the message out of \p error (and frees it).
std::string takeMessage(GError *&error)
{
	std::string text = error && error->message ? error->message : "unknown error";
	g_clear_error(&error);
	return text;
}

struct GObjectUnref {
	void operator()(gpointer p) const
	{
		if (p)
			g_object_unref(p);
	}
};
using CameraPtr = std::unique_ptr<ArvCamera, GObjectUnref>;
using StreamPtr = std::unique_ptr<ArvStream, GObjectUnref>;

ArvPixelFormat arvFormat(PixelFormat f)
{
	switch (f) {
	case PixelFormat::Mono8:
		return ARV_PIXEL_FORMAT_MONO_8;
	case PixelFormat::BayerRggb8:
		return ARV_PIXEL_FORMAT_BAYER_RG_8;
	case PixelFormat::Bgr8:
		return ARV_PIXEL_FORMAT_RGB_8_PACKED; // swapped to BGR on arrival
	}
	return ARV_PIXEL_FORMAT_MONO_8;
}

void enableFakeIfNamed(const std::string &device)
{
	// Aravis keeps its interface list for the process; enabling twice is harmless.
	static std::mutex mutex;
	const std::lock_guard lock(mutex);
	if (device.starts_with("Fake"))
		arv_enable_interface("Fake");
}

Capabilities queryCapabilities(ArvCamera *camera)
{
	Capabilities caps;
	GError *error = nullptr;
	guint n = 0;
	gint64 *formats = arv_camera_dup_available_pixel_formats(camera, &n, &error);
	g_clear_error(&error);
	for (guint i = 0; formats && i < n; ++i) {
		const auto f = static_cast<ArvPixelFormat>(formats[i]);
		if (f == ARV_PIXEL_FORMAT_MONO_8)
			caps.formats.push_back(PixelFormat::Mono8);
		else if (f == ARV_PIXEL_FORMAT_BAYER_RG_8)
			caps.formats.push_back(PixelFormat::BayerRggb8);
		else if (f == ARV_PIXEL_FORMAT_RGB_8_PACKED)
			caps.formats.push_back(PixelFormat::Bgr8);
	}
	g_free(formats);
	gint wMin = 1, wMax = 1, hMin = 1, hMax = 1;
	arv_camera_get_width_bounds(camera, &wMin, &wMax, &error);
	g_clear_error(&error);
	arv_camera_get_height_bounds(camera, &hMin, &hMax, &error);
	g_clear_error(&error);
	caps.minSize = cv::Size(wMin, hMin);
	caps.maxSize = cv::Size(wMax, hMax);
	arv_camera_get_frame_rate_bounds(camera, &caps.minRate, &caps.maxRate, &error);
	g_clear_error(&error);
	caps.exposure = arv_camera_is_exposure_time_available(camera, &error);
	g_clear_error(&error);
	caps.gain = arv_camera_is_gain_available(camera, &error);
	g_clear_error(&error);
	caps.deviceTimestamps = true;
	return caps;
}

class AravisSource final : public Source
{
public:
	AravisSource(CameraConfig config, CameraPtr camera, Capabilities caps, int buffers,
	             std::int64_t timeoutUs)
	    : config_(std::move(config)), camera_(std::move(camera)), caps_(std::move(caps)),
	      buffers_(buffers), timeoutUs_(timeoutUs),
	      pool_(std::make_shared<FramePool>(
	              core::frameBytes(config_.format, config_.width, config_.height)))
	{}
	~AravisSource() override
	{
		stop();
		// A lost device would only time out on every command.
		if (acquiring_ && !lost_) {
			GError *error = nullptr;
			arv_camera_stop_acquisition(camera_.get(), &error);
			g_clear_error(&error);
		}
		stream_.reset();
	}

	const CameraConfig &config() const override { return config_; }
	Capabilities capabilities() const override { return caps_; }

	Result<void> start() override
	{
		GError *error = nullptr;
		const guint payload = arv_camera_get_payload(camera_.get(), &error);
		if (error)
			return fail("cannot read the payload size: " + takeMessage(error));
		stream_.reset(arv_camera_create_stream(camera_.get(), nullptr, nullptr, &error));
		if (!stream_)
			return fail("cannot open a stream: " + takeMessage(error));
		for (int i = 0; i < buffers_; ++i)
			arv_stream_push_buffer(stream_.get(), arv_buffer_new(payload, nullptr));
		arv_camera_set_acquisition_mode(camera_.get(), ARV_ACQUISITION_MODE_CONTINUOUS,
		                                &error);
		if (error)
			return fail("cannot set continuous acquisition: " + takeMessage(error));
		arv_camera_start_acquisition(camera_.get(), &error);
		if (error)
			return fail("cannot start acquisition: " + takeMessage(error));
		acquiring_ = true;
		stopped_ = false;
		return {};
	}

	void stop() override { stopped_ = true; }

	Result<FramePtr> next() override
	{
		if (!acquiring_ || stopped_)
			return core::makeError(ErrorCode::Cancelled,
			                       "camera '" + config_.id + "' is not streaming");
		// Short waits, so stop() from another thread takes effect quickly.
		std::int64_t waited = 0;
		for (;;) {
			if (stopped_)
				return core::makeError(ErrorCode::Cancelled,
				                       "camera '" + config_.id + "' stopped");
			constexpr std::int64_t slice = 100'000; // us
			ArvBuffer *buffer = arv_stream_timeout_pop_buffer(stream_.get(), slice);
			if (!buffer) {
				waited += slice;
				if (waited >= timeoutUs_) {
					lost_ = true;
					return core::makeError(
					        ErrorCode::IoError,
					        "camera '" + config_.id + "': no frame from " +
					                config_.device + " for " +
					                std::to_string(waited / 1000) +
					                " ms (device lost)");
				}
				continue;
			}
			const std::int64_t hostNs = hostNowNs();
			auto frame = convert(buffer, hostNs);
			arv_stream_push_buffer(stream_.get(), buffer);
			if (!frame)
				return std::unexpected(frame.error());
			if (*frame)
				return *frame;
			waited = 0; // an incomplete buffer: the device is still there
		}
	}

private:
	std::unexpected<core::Error> fail(const std::string &what) const
	{
		return core::makeError(ErrorCode::IoError, "camera '" + config_.id + "' (" +
		                                                   config_.device + "): " + what);
	}

	std::uint64_t extend(guint64 id)
	{
		if (!haveLast_) {
			haveLast_ = true;
			lastId_ = id;
			sequence_ = id;
			return sequence_;
		}
		std::uint64_t delta = 0;
		if (id <= 0xffff && lastId_ <= 0xffff) {
			// 16-bit GVSP block ids run 1..65535, then 1 again (0 is never
			// used); a device that does use 0 counts it as a frame.
			if (id > lastId_)
				delta = id - lastId_;
			else
				delta = id == 0 ? 65536 - lastId_ : id + 65535 - lastId_;
		} else {
			delta = id > lastId_ ? id - lastId_ : 1;
		}
		lastId_ = id;
		sequence_ += delta;
		return sequence_;
	}

	Result<FramePtr> convert(ArvBuffer *buffer, std::int64_t hostNs)
	{
		// An incomplete buffer does not advance the sequence: the next good
		// frame's number then jumps, and the recorder counts the gap.
		if (arv_buffer_get_status(buffer) != ARV_BUFFER_STATUS_SUCCESS)
			return FramePtr {};
		const std::uint64_t sequence = extend(arv_buffer_get_frame_id(buffer));
		size_t size = 0;
		const auto *data =
		        static_cast<const std::uint8_t *>(arv_buffer_get_data(buffer, &size));
		const int w = arv_buffer_get_image_width(buffer);
		const int h = arv_buffer_get_image_height(buffer);
		const std::size_t expected =
		        core::frameBytes(config_.format, config_.width, config_.height);
		if (w != config_.width || h != config_.height || size < expected)
			return core::makeError(
			        ErrorCode::IoError,
			        "camera '" + config_.id + "': frame of " + std::to_string(w) + "x" +
			                std::to_string(h) + " (" + std::to_string(size) +
			                " bytes), configured " + std::to_string(config_.width) +
			                "x" + std::to_string(config_.height));
		auto frame = pool_->acquire();
		if (config_.format == PixelFormat::Bgr8) {
			for (std::size_t i = 0; i < expected; i += 3) {
				frame->data[i] = data[i + 2];
				frame->data[i + 1] = data[i + 1];
				frame->data[i + 2] = data[i];
			}
		} else {
			std::copy(data, data + expected, frame->data.begin());
		}
		frame->format = config_.format;
		frame->width = w;
		frame->height = h;
		frame->sequence = sequence;
		frame->deviceNs = static_cast<std::int64_t>(arv_buffer_get_timestamp(buffer));
		frame->hostNs = hostNs;
		return FramePtr(std::move(frame));
	}

	CameraConfig config_;
	CameraPtr camera_;
	StreamPtr stream_;
	Capabilities caps_;
	int buffers_;
	std::int64_t timeoutUs_;
	std::shared_ptr<FramePool> pool_;
	bool acquiring_ = false;
	bool lost_ = false;
	std::atomic<bool> stopped_ { true };
	bool haveLast_ = false;
	guint64 lastId_ = 0;
	std::uint64_t sequence_ = 0;
};

class AravisBackend final : public Backend
{
public:
	std::string_view name() const override { return "aravis"; }

	Result<std::vector<DeviceInfo>> enumerate() override
	{
		// The in-process fake is listed too, so the backend can be tried
		// without hardware; GigE discovery broadcasts on every interface.
		enableFakeIfNamed("Fake");
		arv_update_device_list();
		std::vector<DeviceInfo> devices;
		const unsigned n = arv_get_n_devices();
		for (unsigned i = 0; i < n; ++i) {
			DeviceInfo d;
			d.backend = "aravis";
			const char *id = arv_get_device_id(i);
			const char *address = arv_get_device_address(i);
			const char *protocol = arv_get_device_protocol(i);
			const char *model = arv_get_device_model(i);
			const char *vendor = arv_get_device_vendor(i);
			d.device = id ? id : "";
			d.description = std::string(vendor ? vendor : "") + " " +
			                (model ? model : "") + " (" + (protocol ? protocol : "?") +
			                (address ? std::string(", ") + address : std::string()) +
			                ")";
			GError *error = nullptr;
			CameraPtr camera(arv_camera_new(d.device.c_str(), &error));
			g_clear_error(&error);
			if (camera)
				d.capabilities = queryCapabilities(camera.get());
			devices.push_back(std::move(d));
		}
		return devices;
	}

	bool supports(std::string_view feature) const override
	{
		return feature == "exposure" || feature == "gain" ||
		       feature == "device-timestamps" || feature == "enumerate";
	}

	Result<std::unique_ptr<Source>> open(const CameraConfig &config) override
	{
		const std::string who = config.locate("device").prefix() + "camera '" + config.id +
		                        "' (aravis " + config.device + "): ";
		double timeoutMs = std::max(1000.0, 10000.0 / config.rate), buffers = 16;
		for (const auto &[key, value] : config.options)
			if (key != "timeout_ms" && key != "buffers")
				return core::makeError(ErrorCode::InvalidArgument,
				                       config.locate("options." + key).prefix() +
				                               "camera '" + config.id +
				                               "': unknown aravis option '" + key +
				                               "' (known: buffers, timeout_ms)");
		if (auto v = config.numberOption("timeout_ms", timeoutMs); v && *v >= 100)
			timeoutMs = *v;
		else
			return core::makeError(ErrorCode::InvalidArgument,
			                       who + "timeout_ms must be a number of at least 100");
		if (auto v = config.numberOption("buffers", buffers); v && *v >= 2 && *v <= 1024)
			buffers = *v;
		else
			return core::makeError(ErrorCode::InvalidArgument,
			                       who + "buffers must be a number from 2 to 1024");
		if (config.device.empty())
			return core::makeError(
			        ErrorCode::NotFound,
			        who + "no device (an address, a device id, or Fake_1)");
		enableFakeIfNamed(config.device);
		GError *error = nullptr;
		CameraPtr camera(arv_camera_new(config.device.c_str(), &error));
		if (!camera)
			return core::makeError(ErrorCode::NotFound, who + takeMessage(error));
		const Capabilities caps = queryCapabilities(camera.get());
		if (std::find(caps.formats.begin(), caps.formats.end(), config.format) ==
		    caps.formats.end())
			return core::makeError(
			        ErrorCode::InvalidArgument,
			        who + "cannot deliver " +
			                std::string(core::pixelFormatName(config.format)));
		if (config.width < caps.minSize.width || config.width > caps.maxSize.width ||
		    config.height < caps.minSize.height || config.height > caps.maxSize.height)
			return core::makeError(ErrorCode::InvalidArgument,
			                       who + "size " + std::to_string(config.width) + "x" +
			                               std::to_string(config.height) +
			                               " is outside the camera's " +
			                               std::to_string(caps.minSize.width) + "x" +
			                               std::to_string(caps.minSize.height) + ".." +
			                               std::to_string(caps.maxSize.width) + "x" +
			                               std::to_string(caps.maxSize.height));
		auto set = [&](const char *what, auto call) -> Result<void> {
			call(&error);
			if (error)
				return core::makeError(ErrorCode::InvalidArgument,
				                       who + "cannot set " + what + ": " +
				                               takeMessage(error));
			return {};
		};
		ArvCamera *cam = camera.get();
		if (auto r = set("the pixel format",
		                 [&](GError **e) {
			                 arv_camera_set_pixel_format(cam, arvFormat(config.format),
			                                             e);
		                 });
		    !r)
			return std::unexpected(r.error());
		if (auto r = set("the region",
		                 [&](GError **e) {
			                 arv_camera_set_region(cam, 0, 0, config.width,
			                                       config.height, e);
		                 });
		    !r)
			return std::unexpected(r.error());
		if (auto r = set(
		            "the frame rate",
		            [&](GError **e) { arv_camera_set_frame_rate(cam, config.rate, e); });
		    !r)
			return std::unexpected(r.error());
		if (config.exposureUs > 0)
			if (auto r = set("the exposure",
			                 [&](GError **e) {
				                 arv_camera_set_exposure_time(cam,
				                                              config.exposureUs, e);
			                 });
			    !r)
				return std::unexpected(r.error());
		if (config.gain > 0)
			if (auto r = set(
			            "the gain",
			            [&](GError **e) { arv_camera_set_gain(cam, config.gain, e); });
			    !r)
				return std::unexpected(r.error());
		gint x = 0, y = 0, w = 0, h = 0;
		arv_camera_get_region(cam, &x, &y, &w, &h, &error);
		g_clear_error(&error);
		if (w != config.width || h != config.height)
			return core::makeError(ErrorCode::InvalidArgument,
			                       who + "asked for " + std::to_string(config.width) +
			                               "x" + std::to_string(config.height) +
			                               ", the camera set " + std::to_string(w) +
			                               "x" + std::to_string(h));
		return std::unique_ptr<Source>(std::make_unique<AravisSource>(
		        config, std::move(camera), caps, static_cast<int>(buffers),
		        static_cast<std::int64_t>(timeoutMs * 1000)));
	}
};

} // namespace

} // namespace timeslice::capture

TS_REGISTER_BACKEND(timeslice::capture::AravisBackend, aravis)
