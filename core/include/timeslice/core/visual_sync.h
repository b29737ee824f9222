// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Visual time alignment of cameras that were not synchronised: a flash (or
// a light switched on or off) changes the brightness of every camera's
// whole picture at one instant, and how much of that change each frame
// shows tells where the instant fell within the frame's exposure.
//
// A sensor integrates light over its exposure window. Frame n of a camera,
// centred on its time t(n) and exposed for e seconds, sees the window
// [t - e/2, t + e/2]; a flash lighting [onset, onset + duration] adds to
// its mean level the share of the window the flash covers:
//
//   level(n) = baseline(t) + amplitude * |[t - e/2, t + e/2] ∩ [onset, onset + duration]| / e
//
// so a frame that straddles an edge of the flash is partly bright, and the
// fraction gives the edge's time to a small part of a frame interval. The
// baseline is the scene's own mean level, which moving objects change a
// little from frame to frame; it is modelled as a straight line in time
// over a few frames before and after each event. findBrightnessEvents()
// fits this model by least squares over onset and duration, the baseline
// and amplitude solved in closed form for each candidate, and for each
// duration the best onset found exactly (the cost is a ratio of quadratics
// between the onsets where an edge crosses an exposure's start or end).
//
// The data do not always single out one fit, and then several fit exactly
// as well (they tie):
//  - an edge that falls between two exposures (e shorter than the frame
//    interval) changes no frame's fraction: every time in that gap fits;
//  - a pulse that lights only two frames, neither of them between two
//    other lit ones, cannot be told from a shorter, brighter pulse: the
//    frames give the ratio of their shares, not the shares.
// Among ties the estimator takes the fit with the least light (the
// smallest amplitude: the brightest frame was lit for all of its exposure,
// which is so whenever some exposure lies wholly inside the pulse, and
// always for pulses longer than a frame interval plus an exposure), and
// among those the middle. Each event carries the intervals of onsets and ends within that
// choice's ties and noise, and its confidence says how well the onset is
// pinned. visualOffsets() matches the events of several cameras and,
// because one flash lasts equally long for every camera, fits the duration
// to all of them at once: an onset that fell in one camera's gap is pinned
// through the duration and the end, and a camera whose frames see both
// edges and a whole exposure inside the pulse pins the duration (and the
// amplitude) for the others.
//
// The levels must be linear in the light. A sensor that clips takes less
// than its share of a flash, which skews the partly lit frames:
// brightnessSeries() averages only the pixels that never clip. (A gamma
// curve bends them too; levels of gamma-encoded video should be linearised
// first.)
#pragma once

#include <limits>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"

namespace timeslice::core {

/// \brief The mean grey level of a frame, in 8-bit levels (0 to 255).
///
/// A flash lights all of the frame, while a moving object changes only a
/// part, so the mean is what rises most for the one and least for the
/// other. A BGR frame's grey is 0.114 B + 0.587 G + 0.299 R (OpenCV's
/// BGR2GRAY weights) before rounding; a Bayer mosaic may be passed as
/// CV_8UC1 (its mean is the mean of its samples).
/// \param[in] frame CV_8UC1 or CV_8UC3 (BGR), not empty.
/// \param[in] mask Empty (the whole frame), or CV_8UC1 of the frame's size:
///            the mean is over the pixels where it is not 0.
/// \retval ErrorCode::InvalidArgument Empty, another type, or a mask of
///         another type or size, or one that keeps no pixel.
/// \context Thread-safe.
Result<double> meanBrightness(const cv::Mat &frame, const cv::Mat &mask = cv::Mat());

/// \brief 8-bit level from which a sample counts as clipped.
inline constexpr int kVisualClipLevel = 250;

/// \brief Fewest unclipped pixels brightnessSeries() averages over; with
/// fewer it averages the whole frame.
inline constexpr int kVisualMinPixels = 16;

/// \brief One camera's brightness over time, the input of the estimators.
struct BrightnessSeries {
	/// Each frame's exposure centre, in seconds on the camera's own clock
	/// (any origin), strictly increasing.
	std::vector<double> timesS;
	/// Mean brightness of each frame (meanBrightness(), or any linear
	/// measure of the light), as many as timesS.
	std::vector<double> level;
	/// Length of every frame's exposure, in seconds (> 0); the whole frame
	/// interval for an open shutter.
	double exposureS = 0;
};

/// \brief One camera's brightness series from its frames, over the pixels
/// that never clip.
///
/// A sample that clips during a flash takes less than its share of the
/// light, so a frame that sees part of the flash looks brighter than its
/// share and the fit would place the edges off (by milliseconds, where a
/// bright scene clips in much of the frame). So a pixel any of whose
/// channels reaches kVisualClipLevel in any of \p frames is left out of
/// every frame's mean (meanBrightness() with that mask); where fewer than
/// kVisualMinPixels stay, the whole frames are averaged.
/// \param[in] frames The camera's frames in time order: CV_8UC1 or CV_8UC3
///            (BGR), all of one size and type, at least 4.
/// \param[in] timesS Each frame's exposure centre on the camera's clock.
/// \param[in] exposureS The exposure length (BrightnessSeries::exposureS).
/// \retval ErrorCode::InvalidArgument The frames are empty, differ in size
///         or type, are of another type, or timesS is not as long as frames.
/// \context Thread-safe.
Result<BrightnessSeries> brightnessSeries(const std::vector<cv::Mat> &frames,
                                          const std::vector<double> &timesS, double exposureS);

/// \brief A global brightness event found in one camera's frames.
///
/// A pulse (a flash: the level rises and comes back, or falls and comes
/// back) has a finite duration; a step (a light switched on or off for the
/// rest of the series) has durationS = +infinity and no end.
struct VisualEvent {
	/// Start of the event, in seconds on the camera's clock: the fitted time
	/// (the middle of the onsets that tie, at the least-light duration).
	double onsetS = 0;
	/// Length of the event in seconds (+infinity for a step): the middle of
	/// the durations that tie with the least light.
	double durationS = std::numeric_limits<double>::infinity();
	/// Change of level while the event is on (signed; negative: darker), in
	/// the series' level units.
	double amplitude = 0;
	/// How well the data pin onsetS, in [0, 1]: 1 when only onsets within
	/// a small fraction of a frame interval fit (kVisualPinnedFraction of
	/// it, or less), falling towards 0 as the interval of onsets that fit
	/// widens (an onset between two exposures: the whole gap fits) or as
	/// the event sinks into the level's noise. Precisely
	/// 1 / (1 + (h / (kVisualPinnedFraction T))^2) * snr^2 / (snr^2 + 25),
	/// h half the width of onsetMinS..onsetMaxS, T the median frame
	/// interval, snr = |amplitude| / sigma (sigma as for onsetMinS).
	double confidence = 0;
	/// Onsets (seconds) that fit with the least light: those whose cost is
	/// within 4 sigma^2 of the best for any duration that ties with the
	/// least light (a gap between exposures; about 1% of an exposure each
	/// way where a frame straddles the onset). sigma^2 is the residual
	/// variance of the fit, but at least (kVisualModelError amplitude)^2.
	double onsetMinS = 0;
	double onsetMaxS = 0; ///< See onsetMinS.
	/// Ends (seconds) as for the onset; +infinity for a step.
	double endMinS = std::numeric_limits<double>::infinity();
	double endMaxS = std::numeric_limits<double>::infinity(); ///< See endMinS.
	/// End of the event, onsetS + durationS; +infinity for a step.
	double endS = std::numeric_limits<double>::infinity();
	/// Durations (seconds) whose best cost is within 4 sigma^2 of the best,
	/// whatever their light; +infinity for a step. Frames that each see
	/// only part of a short pulse cannot tell a long faint pulse from a
	/// short bright one: then this is wide.
	double durationMinS = std::numeric_limits<double>::infinity();
	double durationMaxS = std::numeric_limits<double>::infinity(); ///< See durationMinS.
};

/// \brief Fraction of a frame interval within which an edge counts as
/// pinned by the data (the scale of VisualEvent::confidence and
/// CameraOffset::confidence).
inline constexpr double kVisualPinnedFraction = 0.05;

/// \brief Error of the box model, as a fraction of an event's amplitude,
/// that every fit is taken to carry at least (the rounding of 8-bit levels,
/// scene motion, what clipping is left): a fit's residual can be all but
/// zero while its partly lit frames are off by this much, which the edges
/// absorb. It sets the narrowest intervals an edge is known within, about
/// 2 kVisualModelError exposures.
inline constexpr double kVisualModelError = 0.005;

/// \brief Options of findBrightnessEvents().
struct VisualEventOptions {
	/// Smallest change of level that counts as an event, in level units
	/// (grey levels for meanBrightness()).
	double minAmplitude = 2.0;
	/// An edge must also change the level by this many times the robust
	/// noise of the frame-to-frame differences (1.4826 times their median
	/// absolute deviation), so scene motion does not count as an event.
	double noiseFactor = 8.0;
	/// Longest pulse, in seconds: a rise and a fall further apart are two
	/// steps.
	double maxDurationS = 2.0;
	/// Frames before and after an event that fix its local baseline (a
	/// straight line in time, for scene motion and slow drift); fewer where
	/// the series or a neighbouring event is nearer (at least 1 each side).
	int contextFrames = 4;

	/// \brief Invalid when a value is not finite, minAmplitude or
	/// maxDurationS is not positive, noiseFactor is negative, or
	/// contextFrames is not in 1..100; nothing is adjusted.
	Validation validate() const;
};

/// \brief Finds the global brightness events of one camera and times them
/// to a fraction of a frame interval.
///
/// Edges are frame-to-frame level changes beyond both thresholds of \p
/// options, within at most two consecutive differences of one sign (a
/// frame that straddles the edge splits it between two): a change spread
/// over more frames is the scene moving, not a light. An edge followed by one of the opposite sign
/// and a similar size (a third to three times) within maxDurationS is a
/// pulse, else a step. Each event is then fitted over its frames and its
/// context: level = b0 + b1 t + amplitude * overlap / e (see the file
/// comment) by least squares, the line and amplitude solved in closed form
/// and the best onset for each duration found exactly; durations are
/// searched on a grid of a 25th of the shorter of exposure and frame
/// interval and refined by golden section to under a microsecond. Fits
/// within rounding of the best tie; among them the one with the least
/// light, and the middle of those, is the event (see VisualEvent).
///
/// \param[in] camera The series; at least 4 frames.
/// \return The events in time order; empty when the series has none (not
///         an error: most of a take shows no flash).
/// \retval ErrorCode::InvalidArgument timesS and level differ in size, have
///         fewer than 4 entries, a value is not finite, times do not
///         increase, exposureS is not positive, or \p options is invalid.
/// \context Thread-safe (no shared state); deterministic.
Result<std::vector<VisualEvent>> findBrightnessEvents(const BrightnessSeries &camera,
                                                      const VisualEventOptions &options = {});

/// \brief How a camera's clock is to be moved to agree with the reference's.
struct CameraOffset {
	/// Seconds to add to the camera's own clock to put it on the reference
	/// camera's (camera 0's): an event at time t on this camera's clock is
	/// at t + offsetS on the reference's. Example: the reference's frames
	/// start 12 ms after this camera's, so a flash at 400 ms on this clock
	/// is at 388 ms on the reference's, and offsetS = -0.012. 0 for camera 0.
	double offsetS = 0;
	/// Half width (seconds) of the offsets the events allow: for each event,
	/// both cameras' onset half widths at the shared duration plus how far
	/// the offset moves over the durations that duration is uncertain
	/// within; over several events, 1 / sqrt(sum of 1 / each squared). 0 for
	/// camera 0.
	double uncertaintyS = 0;
	/// 1 / (1 + (uncertaintyS / (kVisualPinnedFraction T))^2), T the larger
	/// of the two cameras' median frame intervals: near 1 for an offset
	/// pinned to well under a twentieth of a frame, near 0 for one only
	/// known to within a gap between exposures. 1 for camera 0.
	double confidence = 1;
	/// Events of this camera matched with the reference's and averaged.
	int events = 0;
};

/// \brief Options of visualOffsets().
struct VisualSyncOptions {
	VisualEventOptions events; ///< How each camera's events are found.
	/// Largest |offset| considered, in seconds; +infinity: any. With a
	/// single event every offset is possible, and the events pick it.
	double maxOffsetS = std::numeric_limits<double>::infinity();
	/// Two events are the same when, once a candidate offset has aligned
	/// one pair, their onsets are this close (seconds).
	double matchToleranceS = 0.1;
	/// Offsets given by a camera's different events (and durations of one
	/// event in different cameras) may differ by this much (seconds) beyond
	/// their own uncertainty; more is reported as inconsistent.
	double maxDisagreementS = 0.005;

	/// \brief Invalid when events is, or a value is not positive (or NaN).
	Validation validate() const;
};

/// \brief Offsets that put every camera on camera 0's clock, from the
/// global brightness events all of them saw.
///
/// Events are found in each camera (findBrightnessEvents()), then matched
/// to camera 0's: every pair of events of one kind and sign (pulse or step,
/// brighter or darker) proposes an offset, and the one that matches most
/// events within matchToleranceS wins (then the smallest residual, then the
/// smallest |offset|); each event is matched at most once. An event may be
/// missing in some cameras; events camera 0 did not see are not used. For
/// each of camera 0's pulses, the duration is fitted to every camera that
/// saw it at once: the least squares of all their costs (each over its own
/// sigma^2, see VisualEvent::onsetMinS), among ties the least light (the
/// smallest sum of each camera's amplitude over its own least-light one),
/// and the middle of those. Each camera's onset is then its best for that
/// duration (the middle of those that tie): where a camera's onset fell
/// between exposures but its end did not, the end pins it, and a camera
/// that pins both edges and the amplitude pins the duration for all. A
/// step's onset is each camera's own. A camera's offset averages its
/// events' (weighted by the inverse square of each one's uncertainty).
///
/// \param[in] cameras One series per camera, camera 0 the reference; each
///            on its own clock.
/// \return One offset per camera (camera 0's is 0).
/// \retval ErrorCode::InvalidArgument No cameras, a series is malformed
///         (see findBrightnessEvents(); the message names the camera), or
///         \p options is invalid.
/// \retval ErrorCode::InvalidData A camera shows no event, none of its
///         events matches camera 0's, or its events are inconsistent (two
///         events give offsets, or one event in two cameras durations, that
///         differ by more than maxDisagreementS beyond their uncertainty);
///         the message names the camera and the times.
/// \context Thread-safe (no shared state); deterministic.
Result<std::vector<CameraOffset>> visualOffsets(const std::vector<BrightnessSeries> &cameras,
                                                const VisualSyncOptions &options = {});

} // namespace timeslice::core
