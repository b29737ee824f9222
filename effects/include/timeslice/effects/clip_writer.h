// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::effects {

/// \brief A frame rate as an exact fraction, frames per second = num / den.
///
/// Built from a fraction ({24000, 1001}) or from a number: an integer stays
/// an integer; 23.976, 23.98, 29.97, 59.94 and every other rate within 0.02%
/// of N * 1000 / 1001 for an integer N become N * 1000 / 1001 exactly;
/// and anything else becomes the nearest fraction with a denominator of at
/// most 1001 (12.5 is 25/2). A number that is not positive and finite gives
/// {0, 1}, which ClipSpec::validate() rejects.
struct FrameRate {
	int num = 0; ///< Frames, > 0 in a valid rate.
	int den = 1; ///< Per this many seconds, > 0.

	constexpr FrameRate() = default;
	/// \brief The fraction \p numerator / \p denominator, as given.
	constexpr FrameRate(int numerator, int denominator) : num(numerator), den(denominator) {}
	/// \brief The fraction for \p fps, as described above (implicit, so
	/// `spec.fps = 25;` reads naturally).
	FrameRate(double fps);

	/// \brief num / den.
	double value() const { return den != 0 ? static_cast<double>(num) / den : 0.0; }

	friend bool operator==(const FrameRate &, const FrameRate &) = default;
};

/// \brief What openClipWriter() writes, chosen by the output's name.
enum class ClipFormat {
	Mp4H264, ///< `*.mp4`: H.264 (libx264), yuv420p, AAC audio.
	MovProRes, ///< `*.mov`: ProRes 422 HQ (prores_ks), yuv422p10le, PCM s24le audio.
	MkvFfv1, ///< `*.mkv`: FFV1 version 3, lossless RGB, FLAC audio.
	ExrSequence, ///< `NAME%04d.exr`: OpenEXR, half float RGB, ZIP compression.
	DpxSequence, ///< `NAME%04d.dpx`: DPX, 10-bit RGB.
	TiffSequence, ///< `NAME%04d.tif` or `.tiff`: 16-bit RGB TIFF, ZIP compression.
	PngSequence, ///< `NAME%04d.png`: 8-bit RGB PNG, 16-bit for float frames.
};

/// \brief "mp4 (H.264)", "exr sequence", ...: for messages.
std::string_view clipFormatName(ClipFormat format);

/// \brief The format \p output names: its extension (case-insensitive), and
/// for the image formats a frame-number field in the file name, `%d` or
/// `%0Nd` with N from 1 to 9, exactly once and nowhere else a `%`.
/// \retval core::ErrorCode::InvalidArgument An unknown extension, an image
///         extension without a frame-number field, a video name with one, or
///         a malformed field; the message names \p output.
core::Result<ClipFormat> clipFormatOf(const std::filesystem::path &output);

/// \brief Whether this build can write \p format: the video formats need
/// FFmpeg with the encoders named in ClipFormat (libx264, prores_ks, ffv1,
/// aac, pcm_s24le, flac); the sequences need only OpenImageIO's plugins.
bool clipFormatAvailable(ClipFormat format);

/// \brief Frame \p number of the image sequence \p pattern: the pattern's
/// frame-number field replaced by the number, zero-padded to the field's
/// width (`shot_%05d.dpx`, 7 -> `shot_00007.dpx`).
/// \retval core::ErrorCode::InvalidArgument \p pattern is not an image
///         sequence (clipFormatOf()), or \p number is negative.
core::Result<std::filesystem::path> sequenceFramePath(const std::filesystem::path &pattern,
                                                      int number);

/// \brief Where writeSidecar() puts the JSON of \p output: `<output>.json`
/// for a video file (`clip.mp4` -> `clip.mp4.json`); for an image sequence,
/// in the sequence's folder, the pattern's file name without its
/// frame-number field and the `_`, `.`, `-` or spaces beside it, plus
/// `.json` (`shots/take3_%04d.exr` -> `shots/take3.exr.json`, `%04d.exr` ->
/// `frames.exr.json`). The name is computed only; nothing is checked.
std::filesystem::path sidecarPath(const std::filesystem::path &output);

/// \brief What a clip is: size, rate, expected length, container metadata
/// and the encoder settings that are the caller's to choose.
struct ClipSpec {
	/// Frame size in pixels. Every frame written must have this size. H.264
	/// 4:2:0 needs an even width and height (an odd size is refused, not
	/// padded: use `.mov` or `.mkv`, or crop or pad before writing); the
	/// other formats take any size.
	cv::Size size;
	/// Frames per second, exact (FrameRate): frame n is presented at
	/// n * den / num seconds from the start. At most 1000.
	FrameRate fps;
	/// Frames the caller will write, 0 when not known in advance. When
	/// given, write() refuses a frame beyond it, finish() refuses a shorter
	/// clip, an audio track is checked against it when the writer opens, and
	/// every name of an image sequence is checked for an existing file then.
	int frames = 0;
	/// Number of the first image of a sequence (its file name); later frames
	/// count up from it. Ignored by the video formats. >= 0.
	int firstFrame = 1;
	/// Written as text into the container (MP4 and MOV: `mdta` metadata
	/// keys; MKV: global tags, whose names Matroska upper-cases) and into every image's header
	/// (EXR: string attributes; PNG: text chunks; DPX and TIFF have no place for free-form
	/// keys, use writeSidecar()). Keys are non-empty; for example
	/// "timeslice:shot" with the shot's JSON.
	std::map<std::string, std::string> metadata;
	/// H.264 constant rate factor, 0 (lossless) to 51; 18 is close to
	/// visually lossless.
	int crf = 18;
	/// x264 preset: ultrafast, superfast, veryfast, faster, fast, medium,
	/// slow, slower, veryslow or placebo.
	std::string preset = "medium";
	/// Threads each encoder may use, 1 to 64 (x264 frame threads, ProRes and
	/// FFV1 slice threads); audio encoders use one. The video files are
	/// deterministic: the same frames with the same spec give the same bytes
	/// (no wall-clock time, random identifier or library version is
	/// written). x264's bytes depend on this count; ProRes's and FFV1's do
	/// not (FFV1 always codes 4 slices).
	int threads = 2;
	/// Replace existing files of the same names. Off: an existing output
	/// (or, for a sequence, frame or sidecar) is an error and stays as it is.
	/// A sequence written over a longer one leaves the older frames beyond
	/// its own last frame in place.
	bool overwrite = false;
	/// JSON text for sidecarPath() of the output, written with the clip;
	/// empty for none. openClipWriter() checks the sidecar's name as it
	/// checks the output's (it must not exist unless \p overwrite).
	/// finish() writes it to a hidden temporary and syncs it once the clip
	/// is complete, renames it into place, then renames the clip's files;
	/// should that fail, the sidecar is removed again. So a clip under its
	/// final name always has its sidecar beside it, and a clip that fails,
	/// or whose sidecar cannot be written, leaves neither. (With
	/// \p overwrite, a failure after the new sidecar replaced an older one
	/// leaves the older clip without a sidecar.)
	std::string sidecar;

	/// \brief Checks every field against the ranges documented above.
	/// \return Valid, or Invalid with a message naming each offending field;
	///         never Adjusted.
	core::Validation validate() const;
};

/// \brief A whole sound track for a clip, cut by the caller to the clip's
/// span (or silence): its duration should match the video's.
struct AudioClip {
	int sampleRate = 48000; ///< Samples per second per channel, 8000 to 192000.
	int channels = 2; ///< 1 to 8, in FFmpeg's default layout for the count.
	/// Interleaved samples, nominally in [-1, 1] (clipped there when
	/// written); a whole number of sample frames, at least one.
	std::vector<float> samples;

	/// \brief Sample frames (samples per channel).
	std::size_t frameCount() const
	{
		return channels > 0 ? samples.size() / static_cast<std::size_t>(channels) : 0;
	}
};

/// \brief Writes one finished clip, frame by frame, without ever leaving a
/// half-written file under the output's name.
///
/// Frames are CV_8UC3 BGR or CV_32FC3 BGR with values nominally in [0, 1]
/// (linear or display-referred, as the caller's pipeline has them); the
/// first frame fixes which, and every frame must have ClipSpec::size.
/// EXR keeps float values as they are (as half; 8-bit frames become
/// value / 255). Every integer output rounds to its nearest code after
/// clipping to [0, 1]: 8 bits (PNG from 8-bit frames), 10 bits (DPX,
/// q = round(v * 1023)) or 16 bits (TIFF, PNG from float frames, FFV1 from
/// float frames); H.264 and ProRes round their YCbCr codes (below).
///
/// Video files are written to a hidden temporary in the output's folder
/// (`.NAME.tmp-PID-N.EXT`), renamed onto the output by finish(). Each
/// image of a sequence is written to its own hidden temporary beside its
/// final name, and all are renamed at finish(); should one of those renames
/// fail, the images already renamed are removed again. A writer destroyed
/// without a successful finish(), or after any failure, removes its
/// temporaries and leaves no file behind. (A process killed outright runs
/// no destructor: its hidden temporaries stay, never a final name.)
///
/// The video formats are colour-tagged BT.709 (primaries, transfer,
/// matrix). H.264 and ProRes get limited-range YCbCr with the BT.709 matrix
/// (8-bit 4:2:0 and 10-bit 4:2:2), computed from the frame in float and
/// rounded once; chroma is co-sited with the even luma columns (filtered
/// [1 2 1] / 4) and, for 4:2:0, sited between two rows (their mean), and
/// tagged so ("left"). FFV1 stores the RGB planes themselves (bgr0 for
/// 8-bit frames, gbrp16le for float frames), so the frames come back bit
/// for bit. Timestamps are exact in MP4 and MOV (the time scale is a
/// multiple of the rate's numerator); MKV has Matroska's milliseconds, and
/// the frame duration in nanoseconds.
///
/// \context A writer is used from one thread at a time.
class ClipWriter
{
public:
	virtual ~ClipWriter();

	/// \brief Encodes the next frame (frame number framesWritten()).
	/// \retval core::ErrorCode::InvalidArgument Wrong size or type, a type
	///         other than the first frame's, more frames than
	///         ClipSpec::frames, or the writer has finished or failed. A
	///         wrong frame leaves the writer usable.
	/// \retval core::ErrorCode::IoError Encoding or writing failed (a full
	///         disk, ...); the message names the output. The writer has
	///         removed its temporaries and refuses further frames.
	virtual core::Result<void> write(const cv::Mat &frame) = 0;

	/// \brief Flushes the encoders, writes the rest of the audio, closes and
	/// syncs the files and renames them into place, the sidecar
	/// (ClipSpec::sidecar) first.
	/// \retval core::ErrorCode::InvalidArgument No frame was written, fewer
	///         than ClipSpec::frames, the audio's duration differs from the
	///         video's by more than one frame, or an output appeared under
	///         the final name meanwhile (or the sidecar's; and overwrite is
	///         off).
	/// \retval core::ErrorCode::IoError Writing or renaming failed (the
	///         clip's files or the sidecar).
	/// In every failure nothing is left behind and the writer is spent.
	virtual core::Result<void> finish() = 0;

	/// \brief Frames accepted by write() so far.
	virtual int framesWritten() const = 0;

protected:
	ClipWriter() = default;
	ClipWriter(const ClipWriter &) = delete;
	ClipWriter &operator=(const ClipWriter &) = delete;
};

/// \brief Opens a writer for \p output; the format comes from the name
/// (clipFormatOf()).
///
/// Checks before any frame is rendered: \p spec (ClipSpec::validate()), the
/// audio, that the folder holding \p output exists and takes a new file,
/// that \p output (every frame name when ClipSpec::frames is given, else
/// the first) and the sidecar (when ClipSpec::sidecar is given) do not
/// exist unless ClipSpec::overwrite, and that the encoders are in this
/// build. The audio encoder opens here, the video encoder with the first
/// frame (FFV1's pixel format follows its type).
/// FFmpeg's own log is set to fatal messages only (process-wide, as the
/// other FFmpeg users in Timeslice do): its errors come back in the Results.
///
/// Audio (video formats only): AAC at 96 kb/s per channel in MP4, PCM
/// signed 24-bit in MOV, FLAC 24-bit in MKV. It is copied, and written
/// interleaved with the video as the frames arrive; AAC's encoder delay is
/// recorded in MP4's edit list, so decoded audio starts with the clip.
/// \param[in] audio Borrowed for the call; nullptr for no sound.
/// \retval core::ErrorCode::InvalidArgument Bad name, spec or audio (rate,
///         channels, empty, duration off by more than one frame from
///         ClipSpec::frames), odd size for H.264, or \p output or its
///         sidecar exists.
/// \retval core::ErrorCode::IoError The folder does not exist or does not
///         take a new file; the message names \p output.
/// \retval core::ErrorCode::Unsupported An encoder is not in this build,
///         or audio with an image sequence.
core::Result<std::unique_ptr<ClipWriter>> openClipWriter(const std::filesystem::path &output,
                                                         const ClipSpec &spec,
                                                         const AudioClip *audio = nullptr);

/// \brief Writes \p json to sidecarPath(\p output) atomically: a hidden
/// temporary in the same folder, synced, then renamed into place.
/// \param[in] overwrite Replace an existing sidecar; otherwise one is an
///            error and stays as it is.
/// \retval core::ErrorCode::InvalidArgument \p output is not a clip name
///         (clipFormatOf()), or the sidecar exists and \p overwrite is off.
/// \retval core::ErrorCode::IoError Writing failed; the message names the
///         sidecar; nothing is left behind.
/// A clip's own sidecar is better given to its writer (ClipSpec::sidecar),
/// which never leaves the clip without it.
core::Result<void> writeSidecar(const std::filesystem::path &output, const std::string &json,
                                bool overwrite = false);

} // namespace timeslice::effects
