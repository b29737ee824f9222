// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/visual_sync.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <utility>

namespace timeslice::core {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Steps of the walks over onsets (their ends are then bisected), and the
/// shortest pulse considered: this fraction of the shorter of exposure and
/// frame interval.
constexpr double kOnsetStepFraction = 1.0 / 200;
/// Grid of durations (then refined, and walks' ends bisected), as a
/// fraction of the same.
constexpr double kDurationFraction = 1.0 / 25;
/// Relative difference of light (amplitude) below which two fits that tie
/// count as equally dim (ties leave the amplitude this much play).
constexpr double kLightTie = 1e-6;
/// Smallest uncertainty an edge is given when weighting (seconds): the
/// intervals of noise-free data can be narrower than the refinement.
constexpr double kMinHalfWidthS = 1e-6;

std::string ms(double s)
{
	char text[32];
	std::snprintf(text, sizeof text, "%.3f ms", s * 1e3);
	return text;
}

double median(std::vector<double> values)
{
	if (values.empty())
		return 0;
	const std::size_t mid = values.size() / 2;
	std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid),
	                 values.end());
	double m = values[mid];
	if (values.size() % 2 == 0)
		m = (m + *std::max_element(values.begin(),
		                           values.begin() + static_cast<std::ptrdiff_t>(mid))) /
		    2;
	return m;
}

/// Share of the exposure window of length \p e centred on \p t that
/// [onset, end] covers.
double litShare(double t, double e, double onset, double end)
{
	const double from = t - e / 2, to = t + e / 2;
	return std::max(0.0, std::min(to, end) - std::max(from, onset)) / e;
}

/// One edge: differences first..last, one or two of a run of same-signed
/// frame-to-frame changes (difference i is level[i + 1] - level[i]), so
/// frames first..last + 1.
struct Edge {
	int first = 0;
	int last = 0;
	int sign = 0;
	/// Sum of the edge's differences, less the median difference.
	double size = 0;
};

/// The frames an event's edges span and its fit window.
struct EventFrames {
	Edge rise;
	std::optional<Edge> fall; ///< None: a step.
	int first = 0; ///< First frame of the fit window.
	int last = 0; ///< Last frame of the fit window.
};

/// The boundary between \p inside (cost within \p limit) and \p outside.
template <typename Cost> double bisect(Cost &cost, double inside, double outside, double limit)
{
	for (int k = 0; k < 30; ++k) {
		const double mid = (inside + outside) / 2;
		(cost(mid) <= limit ? inside : outside) = mid;
	}
	return inside;
}

/// The interval around \p best of the values \p cost keeps within \p limit,
/// walked by steps of \p step no further than [lo, hi], its ends bisected.
template <typename Cost>
std::pair<double, double> fitInterval(Cost &&cost, double best, double lo, double hi, double step,
                                      double limit)
{
	auto edgeOf = [&](double direction, double bound) {
		double inside = best;
		for (;;) {
			const double next = inside + direction * step;
			if (direction * (next - bound) >= 0)
				return cost(bound) <= limit ? bound
				                            : bisect(cost, inside, bound, limit);
			if (cost(next) > limit)
				return bisect(cost, inside, next, limit);
			inside = next;
		}
	};
	return { edgeOf(-1, std::min(lo, best)), edgeOf(1, std::max(hi, best)) };
}

/// A minimiser and its cost.
struct Minimum {
	double at = 0;
	double cost = kInf;
};

/// Minimum of \p cost over [lo, hi]: a grid of \p step, then a golden-section
/// search over the grid cells on either side of the best point, down to
/// 1e-6 of a cell (what it finds replaces the grid's best only if lower).
template <typename Cost> Minimum minimise(Cost &&cost, double lo, double hi, double step)
{
	Minimum best { lo, kInf };
	if (!(hi >= lo))
		return best;
	const int steps = static_cast<int>(std::ceil((hi - lo) / step));
	for (int i = 0; i <= steps; ++i) {
		const double v = std::min(hi, lo + i * step);
		if (const double c = cost(v); c < best.cost)
			best = { v, c };
	}
	constexpr double kGolden = 0.6180339887498949;
	double a = best.at - step, b = best.at + step;
	double x1 = b - kGolden * (b - a), x2 = a + kGolden * (b - a);
	double c1 = cost(x1), c2 = cost(x2);
	while (b - a > 1e-6 * step) {
		if (c1 <= c2) {
			b = x2;
			x2 = x1;
			c2 = c1;
			x1 = b - kGolden * (b - a);
			c1 = cost(x1);
		} else {
			a = x1;
			x1 = x2;
			c1 = c2;
			x2 = a + kGolden * (b - a);
			c2 = cost(x2);
		}
	}
	const Minimum refined = c1 <= c2 ? Minimum { x1, c1 } : Minimum { x2, c2 };
	return refined.cost <= best.cost ? refined : best;
}

/// The least-squares fit of one event: level = b0 + b1 t + amplitude w
/// over its window of frames, for candidate onsets and ends.
///
/// The baseline columns (1 and t) are orthonormalised once, and the
/// level's residual r0 after them kept, so a candidate costs one pass: w is
/// made orthogonal to the baseline (w'), and the cost is |r0|^2 - (w'.r0)^2
/// / |w'|^2, with amplitude (w'.r0) / |w'|^2.
class EventFit
{
public:
	EventFit(const BrightnessSeries &series, const EventFrames &frames, double interval)
	    : exposure_(series.exposureS), pulse_(frames.fall.has_value()),
	      unit_(std::min(series.exposureS, interval))
	{
		const auto &t = series.timesS;
		// Where each edge can lie: within the exposures of the frames its
		// change spans (and the gaps between them), and a little beyond.
		const double pad = unit_ / 4;
		auto rangeOf = [&](const Edge &edge) {
			return std::pair {
				t[static_cast<std::size_t>(edge.first)] - exposure_ / 2 - pad,
				t[static_cast<std::size_t>(edge.last + 1)] + exposure_ / 2 + pad
			};
		};
		std::tie(onsetLo_, onsetHi_) = rangeOf(frames.rise);
		if (pulse_)
			std::tie(endLo_, endHi_) = rangeOf(*frames.fall);

		const auto first = static_cast<std::size_t>(frames.first);
		const auto count = static_cast<std::size_t>(frames.last - frames.first + 1);
		t_.assign(t.begin() + frames.first, t.begin() + frames.last + 1);
		q0_ = 1.0 / std::sqrt(static_cast<double>(count));
		double mean = 0;
		for (const double v : t_)
			mean += v;
		mean /= static_cast<double>(count);
		q1_.resize(count);
		double norm = 0;
		for (std::size_t i = 0; i < count; ++i) {
			q1_[i] = t_[i] - mean;
			norm += q1_[i] * q1_[i];
		}
		norm = std::sqrt(norm);
		// A slope needs at least three frames, or it absorbs the event.
		slope_ = count >= 3 && norm > 0;
		for (double &q : q1_)
			q = slope_ ? q / norm : 0.0;
		r0_.resize(count);
		double sum = 0, dot1 = 0;
		for (std::size_t i = 0; i < count; ++i) {
			const double y = series.level[first + i];
			sum += y;
			dot1 += y * q1_[i];
		}
		for (std::size_t i = 0; i < count; ++i) {
			r0_[i] = series.level[first + i] - sum * q0_ * q0_ - dot1 * q1_[i];
			cost0_ += r0_[i] * r0_[i];
		}
		w_.resize(count);
		u_.resize(count);
		v_.resize(count);
	}

	bool pulse() const { return pulse_; }
	/// Sum of squares of the level about its baseline: the scale of costs.
	double residualScale() const { return cost0_; }
	double unit() const { return unit_; }
	double onsetLo() const { return onsetLo_; }
	double onsetHi() const { return onsetHi_; }
	double endLo() const { return endLo_; }
	double endHi() const { return endHi_; }
	/// Frames less fitted parameters (at least 1).
	double dof() const
	{
		const int parameters = (slope_ ? 3 : 2) + (pulse_ ? 2 : 1);
		return std::max(1.0, static_cast<double>(t_.size()) - parameters);
	}

	/// Residual sum of squares for an event lighting [onset, end]
	/// (end = +infinity: a step); \p amplitude receives the fitted amplitude.
	double cost(double onset, double end, double *amplitude = nullptr)
	{
		if (amplitude)
			*amplitude = 0;
		if (!(end > onset))
			return kInf;
		orthogonalLit(onset, end, w_);
		double norm = 0, dotr = 0;
		for (std::size_t i = 0; i < t_.size(); ++i) {
			norm += w_[i] * w_[i];
			dotr += w_[i] * r0_[i];
		}
		// A candidate that lights every frame alike (or none) explains nothing.
		if (norm < 1e-12)
			return cost0_;
		if (amplitude)
			*amplitude = dotr / norm;
		return std::max(0.0, cost0_ - dotr * dotr / norm);
	}

	/// Cost of onset \p onset with duration \p duration (+infinity: a step).
	double costAt(double onset, double duration)
	{
		return cost(onset, pulse_ ? onset + duration : kInf);
	}

	/// Onsets a pulse of \p duration can have (both edges in their ranges).
	std::pair<double, double> onsetRange(double duration) const
	{
		if (!pulse_)
			return { onsetLo_, onsetHi_ };
		return { std::max(onsetLo_, endLo_ - duration),
			 std::min(onsetHi_, endHi_ - duration) };
	}

	/// The best onset of a pulse of \p duration (of a step: any duration).
	///
	/// Exact: between the onsets where an edge crosses an exposure's start
	/// or end, every frame's share is affine in the onset, w = u + s v, so
	/// the cost is |r0|^2 - (p + q s)^2 / (a + b s + c s^2) (p = u'.r0,
	/// q = v'.r0, a = u'.u', b = 2 u'.v', c = v'.v', primes made orthogonal
	/// to the baseline), whose one interior stationary point is at s =
	/// (p b - 2 q a) / (q b - 2 p c). The pieces' ends and those points are
	/// all the candidates. (A grid would miss the narrow valleys of bright,
	/// short pulses that light a sliver of a frame.)
	Minimum bestOnset(double duration)
	{
		const auto [lo, hi] = onsetRange(duration);
		Minimum best { lo, kInf };
		if (!(hi >= lo))
			return best;
		std::vector<double> cuts { lo, hi };
		for (const double t : t_)
			for (const double edge : { t - exposure_ / 2, t + exposure_ / 2 })
				for (const double cut : { edge, pulse_ ? edge - duration : kInf })
					if (cut > lo && cut < hi)
						cuts.push_back(cut);
		std::sort(cuts.begin(), cuts.end());
		auto consider = [&](double o) {
			if (const double c = costAt(o, duration); c < best.cost)
				best = { o, c };
		};
		for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
			const double a = cuts[k], b = cuts[k + 1];
			consider(a);
			if (!(b > a))
				continue;
			orthogonalLit(a, pulse_ ? a + duration : kInf, u_);
			orthogonalLit(b, pulse_ ? b + duration : kInf, v_);
			double p = 0, q = 0, aa = 0, bb = 0, cc = 0;
			for (std::size_t i = 0; i < t_.size(); ++i) {
				const double v = (v_[i] - u_[i]) / (b - a);
				p += u_[i] * r0_[i];
				q += v * r0_[i];
				aa += u_[i] * u_[i];
				bb += 2 * u_[i] * v;
				cc += v * v;
			}
			const double den = q * bb - 2 * p * cc;
			if (den != 0) {
				const double at = (p * bb - 2 * q * aa) / den;
				if (at > 0 && at < b - a)
					consider(a + at);
			}
		}
		consider(hi);
		return best;
	}

	/// The onsets of a pulse of \p duration that cost at most \p limit,
	/// around \p best (which does).
	std::pair<double, double> onsetInterval(double duration, double best, double limit)
	{
		const auto [lo, hi] = onsetRange(duration);
		return fitInterval([&](double o) { return costAt(o, duration); }, best, lo, hi,
		                   unit_ * kOnsetStepFraction, limit);
	}

private:
	/// The shares of [onset, end] of the window's frames, less their
	/// projection on the baseline, into \p out.
	void orthogonalLit(double onset, double end, std::vector<double> &out) const
	{
		double sw = 0, dot1 = 0;
		for (std::size_t i = 0; i < t_.size(); ++i) {
			out[i] = litShare(t_[i], exposure_, onset, end);
			sw += out[i];
			dot1 += out[i] * q1_[i];
		}
		for (std::size_t i = 0; i < t_.size(); ++i)
			out[i] -= sw * q0_ * q0_ + dot1 * q1_[i];
	}

	double exposure_;
	bool pulse_;
	double unit_;
	double onsetLo_ = 0, onsetHi_ = 0, endLo_ = kInf, endHi_ = kInf;
	std::vector<double> t_, q1_, r0_, w_, u_, v_;
	double q0_ = 0;
	bool slope_ = false;
	double cost0_ = 0;
};

/// Runs of frame-to-frame changes beyond the options' thresholds.
std::vector<Edge> findEdges(const BrightnessSeries &series, const VisualEventOptions &options)
{
	const std::size_t n = series.level.size();
	std::vector<double> d(n - 1);
	for (std::size_t i = 0; i + 1 < n; ++i)
		d[i] = series.level[i + 1] - series.level[i];
	// Scene motion and drift set the floor: the median difference is the
	// drift, the median absolute deviation around it the noise.
	const double drift = median(d);
	std::vector<double> deviation(d.size());
	for (std::size_t i = 0; i < d.size(); ++i)
		deviation[i] = std::abs(d[i] - drift);
	const double noise = 1.4826 * median(deviation);
	const double threshold = std::max(options.minAmplitude, options.noiseFactor * noise);
	// A frame that straddles an edge splits its change between two
	// differences; a quarter of the threshold keeps both in the run.
	const double low = threshold / 4;
	std::vector<Edge> edges;
	for (std::size_t i = 0; i < d.size();) {
		const double v = d[i] - drift;
		if (std::abs(v) <= low) {
			++i;
			continue;
		}
		Edge e;
		e.first = static_cast<int>(i);
		e.sign = v > 0 ? 1 : -1;
		while (i < d.size() && std::abs(d[i] - drift) > low &&
		       (d[i] - drift > 0 ? 1 : -1) == e.sign)
			++i;
		e.last = static_cast<int>(i) - 1;
		// A light switched on or off changes at most two differences (the
		// one frame whose exposure straddles it). In a longer run the rest
		// is the scene moving, so the edge is the pair (or single
		// difference) that departs most from the run's other differences
		// (their median, per difference), and a run whose pairs all go
		// with the rest (a panel darkening the view over several frames,
		// say) is no edge. A pair that is the whole run departs from the
		// drift.
		Edge sharp = e;
		double contrast = 0;
		for (int k = e.first; k <= e.last; ++k)
			for (int j = k; j <= std::min(k + 1, e.last); ++j) {
				double sum = 0;
				std::vector<double> rest;
				for (int m = e.first; m <= e.last; ++m) {
					const double dm = d[static_cast<std::size_t>(m)];
					if (m >= k && m <= j)
						sum += dm;
					else
						rest.push_back(dm);
				}
				const double slope = rest.empty() ? drift : median(rest);
				const double departure = (sum - slope * (j - k + 1)) * e.sign;
				if (departure > contrast) {
					contrast = departure;
					sharp.first = k;
					sharp.last = j;
					sharp.size = sum - drift * (j - k + 1);
				}
			}
		if (contrast >= threshold)
			edges.push_back(sharp);
	}
	return edges;
}

/// The residual variance below which a fit counts as exact: rounding of
/// levels around \p amplitude.
double varianceFloor(double amplitude)
{
	return 1e-10 * (amplitude * amplitude + 1);
}

/// One camera's view of one event, with what it takes to fit it again for
/// any duration.
struct Member {
	std::size_t camera = 0;
	EventFit fit;
	double interval = 0; ///< Median frame interval.
	double variance = 1; ///< Residual variance of the best fit (floored).
	/// Cost differences below this are rounding: fits this close to the
	/// best are ties (an edge between exposures, an amplitude the frames
	/// cannot tell).
	double tie = 0;
	double amplitude = 1; ///< |amplitude| of the camera's own least-light fit.

	/// The best onset of a pulse of \p duration, its cost and amplitude.
	struct AtDuration {
		double onset = 0;
		double cost = kInf;
		double amplitude = 0;
	};
	const AtDuration &at(double duration)
	{
		// Every search and walk over durations asks again for some.
		if (const auto it = memo.find(duration); it != memo.end())
			return it->second;
		const Minimum m = fit.bestOnset(duration);
		AtDuration r { m.at, m.cost, 0 };
		if (std::isfinite(m.cost) && std::isfinite(duration))
			fit.cost(m.at, m.at + duration, &r.amplitude);
		return memo.emplace(duration, r).first->second;
	}

	/// The onsets of a pulse of \p duration whose cost is within \p margin
	/// of the best for that duration.
	std::pair<double, double> onsets(double duration, double margin)
	{
		const AtDuration m = at(duration);
		return fit.onsetInterval(duration, m.onset, m.cost + margin);
	}

	std::map<double, AtDuration> memo; ///< at() by duration.
};

/// The duration of a pulse that one camera or several agree on.
struct DurationChoice {
	double duration = 0; ///< The choice.
	double leastLo = 0, leastHi = 0; ///< The tying durations with the least light.
	double lo = 0, hi = 0; ///< Durations whose cost is within the noise of it.
	/// What the choice is uncertain within: the durations that fit with
	/// the least light, and where the costs pin the duration (no ties but
	/// the least-light ones), those within the noise.
	double uncertainLo = 0, uncertainHi = 0;
};

/// The duration of a pulse seen by \p members: the least squares over them
/// all (each camera's cost over its residual variance); among durations
/// that tie, those with the least light (the smallest sum of each camera's
/// amplitude over its own least-light amplitude), and the middle of those.
DurationChoice chooseDuration(std::vector<Member> &members, double from, double to)
{
	double unit = kInf, tie = 0;
	for (const Member &m : members) {
		unit = std::min(unit, m.fit.unit());
		tie += m.tie / m.variance;
	}
	const double step = unit * kDurationFraction;
	auto evaluate = [&](double d) {
		double cost = 0, light = 0;
		for (Member &m : members) {
			const Member::AtDuration &r = m.at(d);
			cost += r.cost / m.variance;
			light += std::abs(r.amplitude) / m.amplitude;
		}
		return std::pair { cost, light };
	};
	auto cost = [&](double d) { return d > 0 ? evaluate(d).first : kInf; };
	const Minimum best = minimise(cost, from, to, step);
	const auto [tieLo, tieHi] = fitInterval(cost, best.at, from, to, step, best.cost + tie);
	auto light = [&](double d) {
		return d >= tieLo && d <= tieHi && cost(d) <= best.cost + tie ? evaluate(d).second
		                                                              : kInf;
	};
	const Minimum least = minimise(light, tieLo, tieHi, step);
	const auto [lo, hi] =
	        fitInterval(light, least.at, tieLo, tieHi, step, least.cost * (1 + kLightTie));
	DurationChoice choice;
	choice.duration = (lo + hi) / 2;
	choice.leastLo = lo;
	choice.leastHi = hi;
	const auto [bandLo, bandHi] =
	        fitInterval(cost, choice.duration, from, to, step, cost(choice.duration) + 4);
	choice.lo = std::min(lo, bandLo);
	choice.hi = std::max(hi, bandHi);
	const bool pinned = tieHi - tieLo <= 2 * step;
	choice.uncertainLo = pinned ? choice.lo : lo;
	choice.uncertainHi = pinned ? choice.hi : hi;
	return choice;
}

/// An onset and what it is known within: at one duration, the middle of
/// the onsets that tie, and the onsets within 4 sigma^2 of the best.
struct OnsetChoice {
	double onset = 0;
	double lo = 0, hi = 0; ///< Onsets within the noise.
};

OnsetChoice chooseOnset(Member &m, double duration)
{
	const auto [tieLo, tieHi] = m.onsets(duration, m.tie);
	const auto [lo, hi] = m.onsets(duration, 4 * m.variance);
	return { (tieLo + tieHi) / 2, std::min(lo, tieLo), std::max(hi, tieHi) };
}

/// What one event's fit found, with what it takes to fit it again.
struct FittedEvent {
	VisualEvent event;
	EventFrames frames;
	double variance = 0; ///< See Member.
	double tie = 0; ///< See Member.
};

/// Fits one event (see findBrightnessEvents()).
FittedEvent fitEvent(const BrightnessSeries &series, const EventFrames &frames, double interval)
{
	std::vector<Member> alone;
	alone.push_back(Member { 0, EventFit(series, frames, interval), interval });
	Member &m = alone.front();
	EventFit &fit = m.fit;
	const double longest = fit.pulse() ? fit.endHi() - fit.onsetLo() : kInf;
	const double shortest = fit.unit() * kOnsetStepFraction;
	// The best fit over every duration (a step has none), for the noise.
	double best = 0, amplitude = 0;
	if (fit.pulse()) {
		best = minimise([&](double v) { return m.at(v).cost; }, shortest, longest,
		                fit.unit() * kDurationFraction)
		               .cost;
		// Ties are chosen from the costs alone; the least-light choice
		// gives the amplitude that the noise floor scales with.
		m.variance = std::max(best / fit.dof(), varianceFloor(0));
		m.tie = 1e-12 * (fit.residualScale() + 1);
		amplitude = m.at(chooseDuration(alone, shortest, longest).duration).amplitude;
	} else {
		const Minimum o = fit.bestOnset(kInf);
		best = o.cost;
		fit.cost(o.at, kInf, &amplitude);
	}
	// The residual may be all but zero while the model is off by more: a
	// camera's rounding, clipping and motion give partial frames errors of
	// the order of kVisualModelError of the amplitude that the edges absorb.
	m.variance = std::max({ best / fit.dof(), varianceFloor(amplitude),
	                        std::pow(kVisualModelError * amplitude, 2) });
	m.tie = 1e-12 * (fit.residualScale() + amplitude * amplitude + 1);
	m.amplitude = std::max(std::abs(amplitude), 1e-12);

	FittedEvent out;
	out.frames = frames;
	VisualEvent &event = out.event;
	if (fit.pulse()) {
		const DurationChoice d = chooseDuration(alone, shortest, longest);
		const OnsetChoice onset = chooseOnset(m, d.duration);
		event.onsetS = onset.onset;
		event.durationS = d.duration;
		event.durationMinS = d.lo;
		event.durationMaxS = d.hi;
		event.endS = onset.onset + d.duration;
		fit.cost(onset.onset, event.endS, &event.amplitude);
		// What fits with the least light: the onsets and ends over all
		// the durations that tie for it (an edge between exposures).
		event.onsetMinS = event.endMinS = kInf;
		event.onsetMaxS = event.endMaxS = -kInf;
		for (const double v : { d.leastLo, d.duration, d.leastHi }) {
			const OnsetChoice o = chooseOnset(m, v);
			event.onsetMinS = std::min(event.onsetMinS, o.lo);
			event.onsetMaxS = std::max(event.onsetMaxS, o.hi);
			event.endMinS = std::min(event.endMinS, o.lo + v);
			event.endMaxS = std::max(event.endMaxS, o.hi + v);
		}
	} else {
		const OnsetChoice onset = chooseOnset(m, kInf);
		fit.cost(onset.onset, kInf, &event.amplitude);
		event.onsetS = onset.onset;
		event.onsetMinS = onset.lo;
		event.onsetMaxS = onset.hi;
	}
	out.variance = m.variance;
	out.tie = m.tie;
	const double halfWidth = (event.onsetMaxS - event.onsetMinS) / 2;
	const double pin = halfWidth / (kVisualPinnedFraction * interval);
	const double snr2 = event.amplitude * event.amplitude / m.variance;
	event.confidence = 1 / (1 + pin * pin) * snr2 / (snr2 + 25);
	return out;
}

Result<double> checkSeries(const BrightnessSeries &s)
{
	if (s.timesS.size() != s.level.size())
		return makeError(ErrorCode::InvalidArgument,
		                 "the series has " + std::to_string(s.timesS.size()) +
		                         " times but " + std::to_string(s.level.size()) +
		                         " levels");
	if (s.timesS.size() < 4)
		return makeError(ErrorCode::InvalidArgument,
		                 "the series has " + std::to_string(s.timesS.size()) +
		                         " frames; at least 4 are needed");
	if (!(std::isfinite(s.exposureS) && s.exposureS > 0))
		return makeError(ErrorCode::InvalidArgument,
		                 "the exposure must be a positive number of seconds, not " +
		                         std::to_string(s.exposureS));
	std::vector<double> intervals;
	for (std::size_t i = 0; i < s.timesS.size(); ++i) {
		if (!std::isfinite(s.timesS[i]) || !std::isfinite(s.level[i]))
			return makeError(ErrorCode::InvalidArgument,
			                 "frame " + std::to_string(i) +
			                         " has a time or level that is not finite");
		if (i > 0) {
			if (!(s.timesS[i] > s.timesS[i - 1]))
				return makeError(ErrorCode::InvalidArgument,
				                 "frame times must increase, but frame " +
				                         std::to_string(i) + " is at " +
				                         std::to_string(s.timesS[i]) + " s after " +
				                         std::to_string(s.timesS[i - 1]) + " s");
			intervals.push_back(s.timesS[i] - s.timesS[i - 1]);
		}
	}
	return median(intervals);
}

/// Events of one camera, with its median frame interval.
struct CameraEvents {
	std::vector<FittedEvent> events;
	double interval = 0;
};

Result<CameraEvents> detect(const BrightnessSeries &camera, const VisualEventOptions &options)
{
	if (const Validation v = options.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, v.message);
	const auto interval = checkSeries(camera);
	if (!interval)
		return std::unexpected(interval.error());
	const std::vector<Edge> edges = findEdges(camera, options);
	const auto &t = camera.timesS;
	auto at = [&](int frame) { return t[static_cast<std::size_t>(frame)]; };

	// A rise and a fall of similar size close enough together are a pulse.
	std::vector<EventFrames> found;
	for (std::size_t i = 0; i < edges.size(); ++i) {
		EventFrames f;
		f.rise = edges[i];
		if (i + 1 < edges.size()) {
			const Edge &next = edges[i + 1];
			const double ratio = std::abs(next.size / f.rise.size);
			if (next.sign == -f.rise.sign && ratio >= 1.0 / 3 && ratio <= 3 &&
			    at(next.first) - at(f.rise.last + 1) <= options.maxDurationS) {
				f.fall = next;
				++i;
			}
		}
		found.push_back(f);
	}
	// Each event's window: its frames and up to contextFrames each side,
	// short of its neighbours' frames.
	const int frames = static_cast<int>(t.size());
	auto lastFrame = [](const EventFrames &f) {
		return (f.fall ? f.fall->last : f.rise.last) + 1;
	};
	for (std::size_t k = 0; k < found.size(); ++k) {
		EventFrames &f = found[k];
		const int lo = k > 0 ? lastFrame(found[k - 1]) + 1 : 0;
		const int hi = k + 1 < found.size() ? found[k + 1].rise.first - 1 : frames - 1;
		f.first =
		        std::max(std::min(lo, f.rise.first), f.rise.first - options.contextFrames);
		f.last = std::min(std::max(hi, lastFrame(f)), lastFrame(f) + options.contextFrames);
	}
	CameraEvents out;
	out.interval = *interval;
	for (const EventFrames &f : found)
		out.events.push_back(fitEvent(camera, f, *interval));
	return out;
}

bool isPulse(const VisualEvent &e)
{
	return std::isfinite(e.durationS);
}

/// Whether \p a and \p b can be the same event: of one kind and sign, and
/// pulses of similar length.
bool compatible(const VisualEvent &a, const VisualEvent &b, double tolerance)
{
	if ((a.amplitude > 0) != (b.amplitude > 0) || isPulse(a) != isPulse(b))
		return false;
	return !isPulse(a) || std::abs(a.durationS - b.durationS) <=
	                              tolerance + 0.5 * std::max(a.durationS, b.durationS);
}

/// For every event of \p other, the index of the event of \p reference it
/// is, or -1 (see visualOffsets()).
std::vector<int> matchEvents(const std::vector<FittedEvent> &reference,
                             const std::vector<FittedEvent> &other,
                             const VisualSyncOptions &options)
{
	std::vector<int> best(other.size(), -1);
	std::tuple<int, double, double> bestScore { 1, kInf, kInf };
	for (const FittedEvent &r : reference)
		for (const FittedEvent &o : other) {
			if (!compatible(r.event, o.event, options.matchToleranceS))
				continue;
			const double offset = r.event.onsetS - o.event.onsetS;
			if (!(std::abs(offset) <= options.maxOffsetS))
				continue;
			// Pair up, nearest first, each event at most once.
			std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
			for (std::size_t a = 0; a < reference.size(); ++a)
				for (std::size_t b = 0; b < other.size(); ++b) {
					const VisualEvent &x = reference[a].event,
					                  &y = other[b].event;
					const double miss =
					        std::abs(x.onsetS - (y.onsetS + offset));
					if (miss <= options.matchToleranceS &&
					    compatible(x, y, options.matchToleranceS))
						pairs.emplace_back(miss, a, b);
				}
			std::sort(pairs.begin(), pairs.end());
			std::vector<int> match(other.size(), -1);
			std::vector<bool> taken(reference.size(), false);
			int count = 0;
			double squares = 0;
			for (const auto &[miss, a, b] : pairs)
				if (!taken[a] && match[b] < 0) {
					taken[a] = true;
					match[b] = static_cast<int>(a);
					++count;
					squares += miss * miss;
				}
			const std::tuple<int, double, double> score { -count, squares,
				                                      std::abs(offset) };
			if (score < bestScore) {
				bestScore = score;
				best = std::move(match);
			}
		}
	return best;
}

/// A time and the half width of the interval it is known within.
struct Estimate {
	double value = 0;
	double halfWidth = 0;
};

/// The offset one event gives each of \p members after the first (the
/// reference, whose event it is); \p fitted are their single-camera fits.
Result<std::vector<Estimate>> eventOffsets(std::vector<Member> &members,
                                           const std::vector<const FittedEvent *> &fitted,
                                           const VisualSyncOptions &options)
{
	std::vector<Estimate> offsets;
	const VisualEvent &r = fitted[0]->event;
	if (!isPulse(r)) {
		// A step has one edge: each camera's onset is its own.
		for (std::size_t k = 1; k < members.size(); ++k) {
			const VisualEvent &o = fitted[k]->event;
			offsets.push_back(
			        { r.onsetS - o.onsetS,
			          (r.onsetMaxS - r.onsetMinS + o.onsetMaxS - o.onsetMinS) / 2 });
		}
		return offsets;
	}
	// The durations every camera allows; the shared one among them.
	double lo = -kInf, hi = kInf, unit = kInf;
	std::size_t loCamera = 0, hiCamera = 0;
	for (std::size_t k = 0; k < members.size(); ++k) {
		const VisualEvent &e = fitted[k]->event;
		if (e.durationMinS > lo) {
			lo = e.durationMinS;
			loCamera = members[k].camera;
		}
		if (e.durationMaxS < hi) {
			hi = e.durationMaxS;
			hiCamera = members[k].camera;
		}
		unit = std::min(unit, members[k].fit.unit());
	}
	if (lo > hi + options.maxDisagreementS)
		return makeError(ErrorCode::InvalidData,
		                 "the events are inconsistent: camera 0's event at " +
		                         ms(r.onsetS) + " lasts at least " + ms(lo) +
		                         " in camera " + std::to_string(loCamera) +
		                         " but at most " + ms(hi) + " in camera " +
		                         std::to_string(hiCamera));
	const double margin = unit * kDurationFraction;
	const DurationChoice d = chooseDuration(
	        members, std::max(unit * kOnsetStepFraction, std::min(lo, hi) - margin),
	        std::max(lo, hi) + margin);
	// Each camera's onset at that duration; how much the offset moves over
	// the durations it is uncertain within adds to its uncertainty.
	std::vector<OnsetChoice> at;
	std::vector<double> atLo, atHi;
	for (Member &m : members) {
		at.push_back(chooseOnset(m, d.duration));
		atLo.push_back(chooseOnset(m, d.uncertainLo).onset);
		atHi.push_back(chooseOnset(m, d.uncertainHi).onset);
	}
	for (std::size_t k = 1; k < members.size(); ++k) {
		const double offset = at[0].onset - at[k].onset;
		const double swing = std::max(std::abs(atLo[0] - atLo[k] - offset),
		                              std::abs(atHi[0] - atHi[k] - offset));
		const double noise = (at[0].hi - at[0].lo + at[k].hi - at[k].lo) / 2;
		offsets.push_back({ offset, noise + swing });
	}
	return offsets;
}

} // namespace

Validation VisualEventOptions::validate() const
{
	std::string message;
	if (!(std::isfinite(minAmplitude) && minAmplitude > 0))
		message += "minAmplitude must be positive; ";
	if (!(std::isfinite(noiseFactor) && noiseFactor >= 0))
		message += "noiseFactor must be 0 or more; ";
	if (!(std::isfinite(maxDurationS) && maxDurationS > 0))
		message += "maxDurationS must be positive; ";
	if (contextFrames < 1 || contextFrames > 100)
		message += "contextFrames must be in 1..100; ";
	if (message.empty())
		return {};
	return { Validity::Invalid, "VisualEventOptions: " + message };
}

Validation VisualSyncOptions::validate() const
{
	Validation v = events.validate();
	std::string message = v.ok() ? "" : v.message + "; ";
	if (!(maxOffsetS > 0))
		message += "maxOffsetS must be positive; ";
	if (!(std::isfinite(matchToleranceS) && matchToleranceS > 0))
		message += "matchToleranceS must be positive; ";
	if (!(std::isfinite(maxDisagreementS) && maxDisagreementS > 0))
		message += "maxDisagreementS must be positive; ";
	if (message.empty())
		return {};
	return { Validity::Invalid, "VisualSyncOptions: " + message };
}

Result<double> meanBrightness(const cv::Mat &frame, const cv::Mat &mask)
{
	if (frame.empty() || (frame.type() != CV_8UC1 && frame.type() != CV_8UC3))
		return makeError(ErrorCode::InvalidArgument,
		                 "meanBrightness: the frame must be a non-empty CV_8UC1 or CV_8UC3 "
		                 "(BGR) image");
	if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != frame.size()))
		return makeError(ErrorCode::InvalidArgument,
		                 "meanBrightness: the mask must be CV_8UC1 of the frame's size");
	if (!mask.empty() && cv::countNonZero(mask) == 0)
		return makeError(ErrorCode::InvalidArgument,
		                 "meanBrightness: the mask keeps no pixel");
	const cv::Scalar m = mask.empty() ? cv::mean(frame) : cv::mean(frame, mask);
	if (frame.channels() == 1)
		return m[0];
	return 0.114 * m[0] + 0.587 * m[1] + 0.299 * m[2];
}

Result<BrightnessSeries> brightnessSeries(const std::vector<cv::Mat> &frames,
                                          const std::vector<double> &timesS, double exposureS)
{
	if (frames.empty() || frames.size() != timesS.size())
		return makeError(ErrorCode::InvalidArgument,
		                 "brightnessSeries: " + std::to_string(frames.size()) +
		                         " frames but " + std::to_string(timesS.size()) + " times");
	const cv::Mat &first = frames.front();
	if (first.empty() || (first.type() != CV_8UC1 && first.type() != CV_8UC3))
		return makeError(
		        ErrorCode::InvalidArgument,
		        "brightnessSeries: frames must be non-empty CV_8UC1 or CV_8UC3 (BGR)");
	// The brightest each pixel's channels ever get.
	cv::Mat peak(first.size(), CV_8UC1, cv::Scalar(0));
	std::vector<cv::Mat> channels;
	for (std::size_t i = 0; i < frames.size(); ++i) {
		if (frames[i].size() != first.size() || frames[i].type() != first.type())
			return makeError(ErrorCode::InvalidArgument,
			                 "brightnessSeries: frame " + std::to_string(i) +
			                         " differs in size or type from frame 0");
		cv::split(frames[i], channels);
		for (const cv::Mat &channel : channels)
			cv::max(peak, channel, peak);
	}
	cv::Mat mask = peak < kVisualClipLevel;
	if (cv::countNonZero(mask) < kVisualMinPixels)
		mask.release();
	BrightnessSeries series;
	series.timesS = timesS;
	series.exposureS = exposureS;
	for (const cv::Mat &frame : frames) {
		auto level = meanBrightness(frame, mask);
		if (!level)
			return makeError(level.error().code,
			                 "brightnessSeries: " + level.error().message);
		series.level.push_back(*level);
	}
	return series;
}

Result<std::vector<VisualEvent>> findBrightnessEvents(const BrightnessSeries &camera,
                                                      const VisualEventOptions &options)
{
	auto found = detect(camera, options);
	if (!found)
		return makeError(ErrorCode::InvalidArgument,
		                 "findBrightnessEvents: " + found.error().message);
	std::vector<VisualEvent> events;
	for (const FittedEvent &f : found->events)
		events.push_back(f.event);
	return events;
}

Result<std::vector<CameraOffset>> visualOffsets(const std::vector<BrightnessSeries> &cameras,
                                                const VisualSyncOptions &options)
{
	if (const Validation v = options.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, "visualOffsets: " + v.message);
	if (cameras.empty())
		return makeError(ErrorCode::InvalidArgument, "visualOffsets: no cameras");
	std::vector<CameraEvents> all;
	for (std::size_t c = 0; c < cameras.size(); ++c) {
		auto events = detect(cameras[c], options.events);
		if (!events)
			return makeError(events.error().code, "visualOffsets: camera " +
			                                              std::to_string(c) + ": " +
			                                              events.error().message);
		if (events->events.empty())
			return makeError(
			        ErrorCode::InvalidData,
			        "visualOffsets: camera " + std::to_string(c) +
			                (c == 0 ? " (the reference)" : "") +
			                " shows no brightness event (no flash or change of "
			                "light stands out of its frames' noise)");
		all.push_back(std::move(*events));
	}
	const std::vector<FittedEvent> &reference = all[0].events;
	// matched[c][j]: camera c's event that is the reference's event j, or -1.
	std::vector<std::vector<int>> matched(cameras.size(),
	                                      std::vector<int>(reference.size(), -1));
	for (std::size_t j = 0; j < reference.size(); ++j)
		matched[0][j] = static_cast<int>(j);
	for (std::size_t c = 1; c < cameras.size(); ++c) {
		const std::vector<int> match = matchEvents(reference, all[c].events, options);
		for (std::size_t k = 0; k < match.size(); ++k)
			if (match[k] >= 0)
				matched[c][static_cast<std::size_t>(match[k])] =
				        static_cast<int>(k);
		if (std::all_of(matched[c].begin(), matched[c].end(), [](int k) { return k < 0; }))
			return makeError(ErrorCode::InvalidData,
			                 "visualOffsets: none of camera " + std::to_string(c) +
			                         "'s " + std::to_string(all[c].events.size()) +
			                         " brightness events matches one of camera 0's " +
			                         std::to_string(reference.size()));
	}

	// perEvent[c]: (reference event, offset that event gives camera c).
	std::vector<std::vector<std::pair<std::size_t, Estimate>>> perEvent(cameras.size());
	for (std::size_t j = 0; j < reference.size(); ++j) {
		std::vector<Member> members;
		std::vector<const FittedEvent *> fitted;
		for (std::size_t c = 0; c < cameras.size(); ++c)
			if (matched[c][j] >= 0) {
				const FittedEvent &f =
				        all[c].events[static_cast<std::size_t>(matched[c][j])];
				members.push_back(
				        Member { c, EventFit(cameras[c], f.frames, all[c].interval),
				                 all[c].interval, f.variance, f.tie,
				                 std::max(std::abs(f.event.amplitude), 1e-12) });
				fitted.push_back(&f);
			}
		auto event = eventOffsets(members, fitted, options);
		if (!event)
			return makeError(event.error().code,
			                 "visualOffsets: " + event.error().message);
		for (std::size_t k = 1; k < members.size(); ++k)
			perEvent[members[k].camera].emplace_back(j, (*event)[k - 1]);
	}

	std::vector<CameraOffset> offsets(cameras.size());
	offsets[0].events = static_cast<int>(reference.size());
	for (std::size_t c = 1; c < cameras.size(); ++c) {
		double weights = 0, sum = 0;
		for (const auto &[j, d] : perEvent[c]) {
			const double w = 1 / std::pow(std::max(d.halfWidth, kMinHalfWidthS), 2);
			weights += w;
			sum += w * d.value;
		}
		const double offset = sum / weights;
		for (const auto &[j, d] : perEvent[c])
			if (std::abs(d.value - offset) > options.maxDisagreementS + d.halfWidth)
				return makeError(
				        ErrorCode::InvalidData,
				        "visualOffsets: the events are inconsistent: camera " +
				                std::to_string(c) +
				                "'s offset from camera 0's event at " +
				                ms(reference[j].event.onsetS) + " is " +
				                ms(d.value) + ", but its events together give " +
				                ms(offset));
		CameraOffset &out = offsets[c];
		out.offsetS = offset;
		out.uncertaintyS = 1 / std::sqrt(weights);
		const double scale =
		        kVisualPinnedFraction * std::max(all[0].interval, all[c].interval);
		out.confidence = 1 / (1 + std::pow(out.uncertaintyS / scale, 2));
		out.events = static_cast<int>(perEvent[c].size());
	}
	return offsets;
}

} // namespace timeslice::core
