// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Image sequences (EXR, DPX, TIFF, PNG) through OpenImageIO: each image to a
// hidden temporary beside its final name, all renamed at finish().
#include <cstdint>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <opencv2/imgproc.hpp>

#include "clip_writer_internal.h"

namespace timeslice::effects::internal {

namespace fs = std::filesystem;
using core::ErrorCode;
using core::makeError;

namespace {

const char *extensionOf(ClipFormat format)
{
	switch (format) {
	case ClipFormat::ExrSequence:
		return "exr";
	case ClipFormat::DpxSequence:
		return "dpx";
	case ClipFormat::TiffSequence:
		return "tif";
	default:
		return "png";
	}
}

std::string oiioError(OIIO::ImageOutput *out)
{
	std::string text = out ? out->geterror() : std::string();
	if (text.empty())
		text = OIIO::geterror();
	return text.empty() ? std::string("no reason given") : text;
}

/// One frame in the file's samples: RGB order, the file's data type, and
/// that type's quantisation (see ClipWriter).
struct Pixels {
	cv::Mat data;
	OIIO::TypeDesc type;
};

Pixels toFilePixels(ClipFormat format, const cv::Mat &frame)
{
	cv::Mat rgb;
	cv::cvtColor(frame, rgb, cv::COLOR_BGR2RGB);
	const bool isFloat = frame.type() == CV_32FC3;
	Pixels p;
	switch (format) {
	case ClipFormat::ExrSequence:
		// Float values stay as they are (OpenImageIO rounds them to half).
		if (isFloat)
			p.data = rgb;
		else
			rgb.convertTo(p.data, CV_32FC3, 1.0 / 255.0);
		p.type = OIIO::TypeDesc::FLOAT;
		break;
	case ClipFormat::DpxSequence: {
		// OpenImageIO keeps the top 10 bits of 16-bit samples: round to the
		// 10-bit code q here and hand it over as q with its top bits
		// repeated below (how a 10-bit code widens to 16 bits).
		cv::Mat codes;
		rgb.convertTo(codes, CV_16UC3, isFloat ? 1023.0 : 1023.0 / 255.0);
		codes = cv::min(codes, 1023);
		p.data.create(codes.size(), CV_16UC3);
		for (int y = 0; y < codes.rows; ++y) {
			const auto *src = codes.ptr<std::uint16_t>(y);
			auto *dst = p.data.ptr<std::uint16_t>(y);
			for (int i = 0; i < codes.cols * 3; ++i)
				dst[i] = static_cast<std::uint16_t>((src[i] << 6) | (src[i] >> 4));
		}
		p.type = OIIO::TypeDesc::UINT16;
		break;
	}
	case ClipFormat::TiffSequence:
		rgb.convertTo(p.data, CV_16UC3, isFloat ? 65535.0 : 257.0);
		p.type = OIIO::TypeDesc::UINT16;
		break;
	default:
		if (isFloat) {
			rgb.convertTo(p.data, CV_16UC3, 65535.0);
			p.type = OIIO::TypeDesc::UINT16;
		} else {
			p.data = rgb;
			p.type = OIIO::TypeDesc::UINT8;
		}
		break;
	}
	return p;
}

class SequenceWriter final : public ClipWriter
{
public:
	static core::Result<std::unique_ptr<ClipWriter>>
	open(const fs::path &output, ClipFormat format, const ClipSpec &spec);

	~SequenceWriter() override { discard(); }

	core::Result<void> write(const cv::Mat &frame) override;
	core::Result<void> finish() override;
	int framesWritten() const override { return frames_; }

private:
	SequenceWriter() = default;

	OIIO::ImageSpec imageSpec(OIIO::TypeDesc type) const;
	core::Result<void> abandon(core::Error error);
	void discard();

	/// A frame written to its temporary, renamed onto its name at finish().
	struct Image {
		fs::path temporary;
		fs::path path;
	};

	fs::path output_;
	ClipFormat format_ = ClipFormat::ExrSequence;
	ClipSpec spec_;
	SequencePattern pattern_;
	std::vector<Image> written_;
	int frames_ = 0;
	int type_ = -1;
	bool finished_ = false;
	bool failed_ = false;
};

core::Result<std::unique_ptr<ClipWriter>>
SequenceWriter::open(const fs::path &output, ClipFormat format, const ClipSpec &spec)
{
	auto pattern = parseSequencePattern(output);
	if (!pattern)
		return std::unexpected(pattern.error());
	std::unique_ptr<SequenceWriter> w(new SequenceWriter());
	w->output_ = output;
	w->format_ = format;
	w->spec_ = spec;
	w->pattern_ = *pattern;
	// Every name known in advance is checked now, before any rendering.
	const int count = spec.frames > 0 ? spec.frames : 1;
	for (int i = 0; i < count; ++i)
		if (auto ok = checkDestination(pattern->frame(spec.firstFrame + i), spec.overwrite);
		    !ok)
			return std::unexpected(ok.error());
	const fs::path first = pattern->frame(spec.firstFrame);
	if (auto ok = probeFolder(first); !ok)
		return std::unexpected(ok.error());
	return std::unique_ptr<ClipWriter>(std::move(w));
}

OIIO::ImageSpec SequenceWriter::imageSpec(OIIO::TypeDesc type) const
{
	const OIIO::TypeDesc fileType =
	        format_ == ClipFormat::ExrSequence ? OIIO::TypeDesc::HALF : type;
	OIIO::ImageSpec spec(spec_.size.width, spec_.size.height, 3, fileType);
	spec.channelnames = { "R", "G", "B" };
	switch (format_) {
	case ClipFormat::ExrSequence: {
		spec.attribute("compression", "zip");
		const int rate[2] = { spec_.fps.num, spec_.fps.den };
		spec.attribute("FramesPerSecond", OIIO::TypeRational, rate);
		break;
	}
	case ClipFormat::DpxSequence:
		spec.attribute("oiio:BitsPerSample", 10);
		break;
	case ClipFormat::TiffSequence:
		spec.attribute("compression", "zip");
		break;
	default:
		break;
	}
	if (format_ == ClipFormat::ExrSequence || format_ == ClipFormat::PngSequence)
		for (const auto &[key, value] : spec_.metadata)
			spec.attribute(key, value);
	return spec;
}

core::Result<void> SequenceWriter::write(const cv::Mat &frame)
{
	const int index = framesWritten();
	if (failed_ || finished_)
		return makeError(ErrorCode::InvalidArgument,
		                 output_.string() + ": the writer has " +
		                         (failed_ ? "failed" : "finished") + "; no more frames");
	if (auto ok = checkFrame(output_, spec_, frame, type_, index); !ok)
		return ok;
	if (spec_.frames > 0 && index >= spec_.frames)
		return makeError(ErrorCode::InvalidArgument,
		                 output_.string() + ": frame " + std::to_string(index) +
		                         " is beyond the " + std::to_string(spec_.frames) +
		                         " frames the sequence was opened for");
	const fs::path path = pattern_.frame(spec_.firstFrame + index);
	if (spec_.frames == 0 && index > 0)
		if (auto ok = checkDestination(path, spec_.overwrite); !ok)
			return abandon(ok.error());
	const Pixels pixels = toFilePixels(format_, frame);
	// The plugin is chosen by the final name; the temporary keeps its extension.
	auto out = OIIO::ImageOutput::create(path.string());
	if (!out)
		return abandon({ ErrorCode::Unsupported,
		                 path.string() + ": no OpenImageIO plugin writes it (" +
		                         oiioError(nullptr) + ")" });
	const Image image { temporaryFor(path), path };
	auto failed = [&](const std::string &what) {
		const std::string reason = oiioError(out.get());
		out.reset(); // closes the file before it is removed
		removeQuietly(image.temporary);
		return abandon({ ErrorCode::IoError,
		                 path.string() + ": cannot write, " + what + " (" + reason + ")" });
	};
	if (!out->open(image.temporary.string(), imageSpec(pixels.type)))
		return failed("cannot create the file");
	if (!out->write_image(pixels.type, pixels.data.data, OIIO::AutoStride,
	                      static_cast<OIIO::stride_t>(pixels.data.step[0])))
		return failed("writing the pixels failed");
	if (!out->close())
		return failed("closing the file failed");
	written_.push_back(image);
	type_ = frame.type();
	++frames_;
	return {};
}

core::Result<void> SequenceWriter::finish()
{
	if (failed_ || finished_)
		return makeError(ErrorCode::InvalidArgument,
		                 output_.string() + ": the writer has " +
		                         (failed_ ? "failed" : "finished") + " already");
	if (frames_ == 0)
		return abandon({ ErrorCode::InvalidArgument,
		                 output_.string() + ": no frame was written" });
	if (spec_.frames > 0 && framesWritten() != spec_.frames)
		return abandon({ ErrorCode::InvalidArgument,
		                 output_.string() + ": " + std::to_string(framesWritten()) +
		                         " frames written, the sequence was opened for " +
		                         std::to_string(spec_.frames) });
	for (const Image &image : written_)
		if (auto ok = syncFile(image.temporary, image.path); !ok)
			return abandon(ok.error());
	auto place = [&]() -> core::Result<void> {
		for (std::size_t i = 0; i < written_.size(); ++i) {
			if (auto ok = moveIntoPlace(written_[i].temporary, written_[i].path,
			                            spec_.overwrite);
			    !ok) {
				// Take back the images already in place: all or nothing.
				for (std::size_t j = 0; j < i; ++j)
					removeQuietly(written_[j].path);
				return ok;
			}
		}
		return {};
	};
	if (auto ok = placeWithSidecar(output_, spec_, place); !ok)
		return abandon(ok.error());
	finished_ = true;
	written_.clear();
	return {};
}

core::Result<void> SequenceWriter::abandon(core::Error error)
{
	discard();
	failed_ = true;
	return std::unexpected(std::move(error));
}

void SequenceWriter::discard()
{
	if (finished_)
		return;
	for (const Image &image : written_)
		removeQuietly(image.temporary);
	written_.clear();
}

} // namespace

bool sequenceFormatAvailable(ClipFormat format)
{
	auto out = OIIO::ImageOutput::create(extensionOf(format));
	return out != nullptr;
}

core::Result<std::unique_ptr<ClipWriter>>
openSequenceWriter(const fs::path &output, ClipFormat format, const ClipSpec &spec)
{
	return SequenceWriter::open(output, format, spec);
}

} // namespace timeslice::effects::internal
