// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Audio time alignment of cameras that were not synchronised: each camera's
// own sound track is decoded (decodeAudio) and cross-correlated against a
// reference camera's (estimateAudioOffset), which gives the offset between
// the two cameras' clocks to a fraction of a sample.
//
// The correlation is GCC-PHAT, the generalised cross-correlation with the
// phase transform (Knapp and Carter, 1976). Both tracks are Fourier
// transformed, their cross spectrum R*(f) O(f) is divided by its own
// magnitude, and the inverse transform of what is left is the correlation.
// Only the phase of each frequency survives, and a delay is a phase that
// grows linearly with frequency, so every frequency votes equally for the
// same lag and the peak is about one sample wide. Why PHAT rather than a
// plain correlation: every camera hears the scene through its own
// microphone, preamplifier and position in the room, so the two tracks
// differ by a filter (a colouring of the spectrum, a different gain, more
// or less reverberation) on top of the delay. A plain correlation is
// dominated by the loudest, usually low, frequencies and its peak is as
// wide as their period (milliseconds); whitening removes the filter's
// magnitude and keeps a sharp peak whatever the colouring.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief A sound track decoded for alignment: mono, at one sample rate.
///
/// Not to be confused with capture::AudioTrack, a device's track as
/// recorded (interleaved channels at the device's rate): this one is what
/// estimateAudioOffset() compares.
struct AudioTrack {
	int sampleRate = 0; ///< Samples per second.
	/// Mono samples, full scale +-1 (lossy decoders may overshoot it
	/// slightly; samples are not clipped). Sample i is at time
	/// startS + i / sampleRate on the file's clock.
	std::vector<float> samples;
	/// Time of samples[0], in seconds, on the file's clock: the clock the
	/// file's video frames are timestamped on, zero at the first video frame
	/// (as the file capture backend stamps them), or zero at the audio
	/// stream's own start in a file without video. 0 for most camera files;
	/// not 0 where the sound starts before or after the picture.
	double startS = 0.0;
	std::string source; ///< Where it came from (the file), for messages.
};

/// \brief Tracks quieter than this RMS (full scale 1; -80 dBFS) count as
/// silent: there is nothing to align on. Digital silence is 0; the self
/// noise of a camera's microphone is typically some 10 to 20 dB above the
/// floor.
inline constexpr double kAudioSilenceRms = 1e-4;

/// \brief Decodes the sound of a media file for alignment.
///
/// Reads the audio stream FFmpeg ranks best (for a camera file, its one
/// audio stream; the same stream the file capture backend keeps) of any
/// file FFmpeg reads (WAV, OGG, FLAC, MP4, MOV, MKV, AVI, ...), downmixes it
/// to mono (libswresample's standard matrix) and resamples it to \p sampleRate with libswresample
/// (which keeps the time of every sample: no delay is added). The codec's start padding (AAC
/// priming, Opus pre-skip) is removed by the decoder as the container asks, so sample 0 is the
/// first sample meant to be heard. Samples are taken as continuous from the first one: gaps in the
/// timestamps are not filled. A file cut short is read up to where it breaks.
///
/// \param[in] file The media file.
/// \param[in] sampleRate The rate to resample to, in Hz (1000 to 384000).
///            16 kHz keeps what alignment needs (speech, claps and clicks
///            are broadband) at a third of the work of 48 kHz.
/// \return The track, with source set to \p file.
/// \retval ErrorCode::NotFound \p file does not exist.
/// \retval ErrorCode::InvalidArgument \p sampleRate is out of range, or
///         \p file is a folder.
/// \retval ErrorCode::InvalidData The file is not a media file FFmpeg reads,
///         its sound does not decode, or there is "no usable audio": no audio
///         stream, a stream that decodes to no samples, or one whose RMS is
///         below kAudioSilenceRms. The message names the file.
/// \retval ErrorCode::Unsupported This build has no FFmpeg.
/// \context Thread-safe: files may be decoded side by side. Works on the
///          calling thread. Sets FFmpeg's log level to fatal only, as the
///          file capture backend does (errors come back as values).
Result<AudioTrack> decodeAudio(const std::filesystem::path &file, int sampleRate = 16000);

/// \brief The offset between two cameras' clocks found in their sound.
///
/// Sign convention: offsetS is the time of a sound on the other track's
/// clock minus its time on the reference's clock. A sound heard at
/// reference time r is heard at other time r + offsetS, and an other-clock
/// time t is reference time t - offsetS. So a camera whose recording
/// started later than the reference's has a negative offset. Example: the
/// reference starts recording at 12:00:00 and the other camera at 12:00:02;
/// a clap at 12:00:05 is at 5 s on the reference's clock and at 3 s on the
/// other's, and offsetS = 3 - 5 = -2 s.
struct AudioOffset {
	double offsetS = 0.0; ///< Other-clock time minus reference-clock time of the same sound, s.
	/// How clearly the correlation singles out that lag, in [0, 1]:
	/// 1 - p2 / p1, where p1 is the height of the GCC-PHAT peak (between
	/// samples, as placed) and p2 the highest sample of the correlation
	/// within the lag range but more than kAudioPeakSeparationS away from
	/// the peak (0 if negative). 1: no competing lag at all; 0: another lag
	/// matches as well (a repetitive sound, or no common sound). Unrelated white noise (0.5 to
	/// 2 s) gives 0.09 on average, above 0.25 in 10 trials of 800 and 0.32 at most; the clips
	/// of one scene in the tests, 0.78 to 0.94.
	double confidence = 0.0;
	/// Height p1 of the peak, between samples: the part of the whitened
	/// cross spectrum that agrees with the lag, in [0, 1] (1: the tracks are
	/// the same sound, filtered and delayed, over their whole length).
	/// Diagnostic; it falls with noise and with how little of each track
	/// the other also heard.
	double peak = 0.0;
};

/// \brief Shortest track estimateAudioOffset() accepts, in seconds.
inline constexpr double kAudioMinTrackS = 0.5;

/// \brief Below this confidence estimateAudioOffset() reports no clear peak.
inline constexpr double kAudioMinConfidence = 0.4;

/// \brief Half width of the main peak that the competing peak p2 of
/// AudioOffset::confidence must lie beyond, in seconds (at least 4 samples):
/// the peak's own neighbours and early echoes are not competitors.
inline constexpr double kAudioPeakSeparationS = 0.002;

/// \brief Relative regulariser of the phase transform: each bin of the
/// cross spectrum C is weighted 1 / (|C| + e), e this times the mean |C|,
/// so bins some 60 dB below the average (empty bands, rounding noise) are
/// not amplified to a full vote.
inline constexpr double kAudioPhatRegulariser = 1e-3;

/// \brief Finds the offset between two tracks of the same scene by GCC-PHAT.
///
/// Both tracks are zero-padded to a power of two at least as long as the
/// longer track plus the lag range (so no lag in range wraps around),
/// transformed, and their cross spectrum is whitened (see
/// kAudioPhatRegulariser; the DC and Nyquist bins are dropped). The inverse
/// transform is searched for its highest (positive) value within +-maxLagS;
/// the peak is then placed to a fraction of a sample as the maximum of the
/// correlation's band-limited (Fourier series) interpolation, by Newton's
/// method on its exact derivatives from the whitened spectrum. Tracks of
/// opposite polarity are not searched for. Deterministic: everything runs
/// on the calling thread in a fixed order, so the result does not depend on
/// the thread count.
///
/// \param[in] reference The reference camera's track.
/// \param[in] other The track to place against it (same sampleRate).
/// \param[in] maxLagS Largest lag searched, in seconds (> 0): the lag is
///            the offset less other.startS - reference.startS (the shift
///            between the two sample arrays); a sound further apart than
///            that is not found. Lags are limited to those where the tracks
///            overlap at all, which also bounds the work.
/// \return The offset (see AudioOffset for the sign), taking both tracks'
///         startS into account.
/// \retval ErrorCode::InvalidArgument The sample rates differ or are not
///         positive, \p maxLagS is not positive, a sample is not finite,
///         or the tracks are too long to correlate in one transform (longer
///         track plus lag range above 2^28 samples: 4.6 hours at 16 kHz).
/// \retval ErrorCode::InvalidData "no usable audio": a track is shorter than
///         kAudioMinTrackS, or the correlation has no clear peak in range
///         (confidence below kAudioMinConfidence; the message gives it).
/// \context Thread-safe (no shared state); one thread.
Result<AudioOffset> estimateAudioOffset(const AudioTrack &reference, const AudioTrack &other,
                                        double maxLagS = 10.0);

} // namespace timeslice::core
