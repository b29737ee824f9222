// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>
#include <opencv2/optflow.hpp>
#include <opencv2/video/tracking.hpp>

#include "cli_common.h"
#if TS_HAVE_AVFILTER
#include "minterpolate_peer.h"
#endif
#include "timeslice/core/solver.h"
#include "timeslice/effects/cpu_renderer.h"

namespace timeslice::app {

namespace fs = std::filesystem;

namespace {

std::vector<fs::path> sortedSubfolders(const fs::path &dir)
{
	std::vector<fs::path> out;
	std::error_code ec;
	for (const auto &entry : fs::directory_iterator(dir, ec))
		if (entry.is_directory())
			out.push_back(entry.path());
	std::sort(out.begin(), out.end());
	return out;
}

/// Triplet folders <set>/<case>/{a, b, truth} with t = 0.5.
EvalSet tripletSet(const fs::path &root, const std::string &name, const std::string &description,
                   const char *a, const char *b, const char *truth)
{
	EvalSet set { name, description, {}, {} };
	for (const fs::path &dir : sortedSubfolders(root))
		if (fs::exists(dir / a) && fs::exists(dir / b) && fs::exists(dir / truth))
			set.cases.push_back({ dir.filename().string(),
			                      dir / a,
			                      dir / b,
			                      { { 0.5, dir / truth } } });
	return set;
}

std::string numbered(const char *pattern, int n)
{
	char buf[64];
	std::snprintf(buf, sizeof(buf), pattern, n);
	return buf;
}

/// A sequence of numbered frames with every \p step -th kept: the frames
/// between two kept ones are held out at t = i / step.
EvalSet keyframeSet(const fs::path &dir, const std::string &name, const std::string &description,
                    const char *pattern, int first, int step)
{
	EvalSet set { name, description, {}, {} };
	for (int k = first; fs::exists(dir / numbered(pattern, k + step)); k += step) {
		EvalCase c { numbered(pattern, k),
			     dir / numbered(pattern, k),
			     dir / numbered(pattern, k + step),
			     {} };
		for (int i = 1; i < step; ++i)
			c.heldOut.push_back(
			        { static_cast<double>(i) / step, dir / numbered(pattern, k + i) });
		set.cases.push_back(std::move(c));
	}
	return set;
}

/// Views on a ring or line: view k rebuilt from k - d and k + d.
EvalSet heldOutViewSet(const fs::path &dir, const std::string &name, const std::string &description,
                       const char *pattern, int first, int last, int d)
{
	EvalSet set { name, description, {}, {} };
	for (int k = first + d; k + d <= last; ++k) {
		const fs::path a = dir / numbered(pattern, k - d),
		               b = dir / numbered(pattern, k + d),
		               truth = dir / numbered(pattern, k);
		if (fs::exists(a) && fs::exists(b) && fs::exists(truth))
			set.cases.push_back({ numbered(pattern, k), a, b, { { 0.5, truth } } });
	}
	return set;
}

/// Where each view of a ring sits: latitude and longitude in degrees.
struct RingAngle {
	double latitude = 0.0, longitude = 0.0;
};

/// Reads a Middlebury multi-view angles file, one "lat lon image" per line.
core::Result<std::map<std::string, RingAngle>> readRingAngles(const fs::path &file)
{
	std::ifstream in(file);
	if (!in)
		return core::makeError(core::ErrorCode::IoError, file.string() + ": cannot read");
	std::map<std::string, RingAngle> angles;
	std::string line;
	for (int number = 1; std::getline(in, line); ++number) {
		if (line.find_first_not_of(" \t\r") == std::string::npos)
			continue;
		std::istringstream fields(line);
		RingAngle angle;
		std::string image;
		if (!(fields >> angle.latitude >> angle.longitude >> image) ||
		    !std::isfinite(angle.latitude) || !std::isfinite(angle.longitude))
			return core::makeError(core::ErrorCode::InvalidData,
			                       file.string() + ":" + std::to_string(number) +
			                               ": expected \"latitude longitude image\"");
		angles[image] = angle;
	}
	return angles;
}

/// Signed difference b - a of two longitudes, in (-180, 180].
double longitudeStep(double a, double b)
{
	double step = std::fmod(b - a, 360.0);
	if (step > 180.0)
		step -= 360.0;
	if (step <= -180.0)
		step += 360.0;
	return step;
}

/// Keeps the cases of a ring set whose truth lies halfway between its key
/// views: all three at one latitude, and both longitude steps \p d times
/// the ring's usual step (the most common one over the set's key-view
/// pairs). A capture ring with gaps (the gantry skipped positions, or
/// a view was retaken from the other hemisphere) otherwise puts views tens
/// of degrees apart, or not between their neighbours at all, into a test of
/// interpolation at t = 0.5.
core::Result<void> keepEvenlySpaced(EvalSet &set, const fs::path &anglesFile, int d)
{
	auto angles = readRingAngles(anglesFile);
	if (!angles)
		return std::unexpected(angles.error());
	auto angleOf = [&](const fs::path &image) -> const RingAngle * {
		auto it = angles->find(image.filename().string());
		return it == angles->end() ? nullptr : &it->second;
	};
	// The usual step, rounded to 0.01 degrees, from consecutive cases.
	std::map<long, int> stepCount;
	for (const EvalCase &c : set.cases) {
		const RingAngle *a = angleOf(c.a), *b = angleOf(c.b);
		if (a && b && a->latitude == b->latitude)
			stepCount[std::lround(std::abs(longitudeStep(a->longitude, b->longitude)) /
			                      (2.0 * d) * 100.0)]++;
	}
	if (stepCount.empty())
		return {};
	const double usual =
	        std::max_element(stepCount.begin(), stepCount.end(),
	                         [](const auto &x, const auto &y) { return x.second < y.second; })
	                ->first /
	        100.0;
	const size_t before = set.cases.size();
	std::erase_if(set.cases, [&](const EvalCase &c) {
		const RingAngle *a = angleOf(c.a), *b = angleOf(c.b),
		                *t = angleOf(c.heldOut[0].truth);
		if (!a || !b || !t || a->latitude != t->latitude || b->latitude != t->latitude)
			return true;
		const double s1 = longitudeStep(a->longitude, t->longitude);
		const double s2 = longitudeStep(t->longitude, b->longitude);
		const double tolerance = 0.05 * usual * d;
		return std::abs(s1 - s2) > tolerance ||
		       std::abs(std::abs(s1) - usual * d) > tolerance;
	});
	if (set.cases.size() != before) {
		char note[256];
		std::snprintf(note, sizeof(note),
		              "%zu of %zu held-out views skipped: not halfway between their key "
		              "views (%s, usual step %.2f degrees)",
		              before - set.cases.size(), before, anglesFile.filename().c_str(),
		              usual);
		set.notes.push_back(note);
	}
	return {};
}

} // namespace

std::vector<std::string> knownSetNames()
{
	return { "middlebury-other",   "davis-triplets",    "ucf101-triplets", "vimeo-septuplets",
		 "davis-selfie-k3",    "templering-1",      "templering-2",    "middlebury2006-2-4",
		 "middlebury2006-1-5", "middlebury2006-0-6" };
}

core::Result<std::vector<EvalSet>> discoverSets(const fs::path &root, bool unevenViews)
{
	std::vector<EvalSet> sets;
	sets.push_back(tripletSet(root / "middlebury-other", "middlebury-other",
	                          "Middlebury flow, frame10i11 from frame10/11", "frame10.png",
	                          "frame11.png", "frame10i11.png"));
	sets.push_back(tripletSet(root / "davis-triplets", "davis-triplets",
	                          "DAVIS, frame10i11 from frame10/11", "frame10.png", "frame11.png",
	                          "frame10i11.png"));
	sets.push_back(tripletSet(root / "ucf101-triplets", "ucf101-triplets",
	                          "UCF101, frame1 from frame0/2", "frame0.png", "frame2.png",
	                          "frame1.png"));
	sets.push_back(tripletSet(root / "vimeo-septuplets" / "00001", "vimeo-septuplets",
	                          "Vimeo-90K, im4 from im3/5", "im3.png", "im5.png", "im4.png"));
	sets.push_back(keyframeSet(root / "davis-selfie", "davis-selfie-k3",
	                           "DAVIS selfie, every 3rd frame kept, 2 rebuilt between",
	                           "%03d.png", 0, 3));
	const fs::path ring = root / "templering";
	for (int d : { 1, 2 }) {
		EvalSet set = heldOutViewSet(ring, "templering-" + std::to_string(d),
		                             "temple ring, view k from k-" + std::to_string(d) +
		                                     " and k+" + std::to_string(d),
		                             "templeR%04d.png", 1, 47, d);
		if (!unevenViews && !set.cases.empty() && fs::exists(ring / "templeR_ang.txt"))
			if (auto ok = keepEvenlySpaced(set, ring / "templeR_ang.txt", d); !ok)
				return std::unexpected(ok.error());
		sets.push_back(std::move(set));
	}
	for (int d : { 1, 2, 3 }) {
		EvalSet set = heldOutViewSet(
		        root / "middlebury2006-7views",
		        numbered("middlebury2006-%d-", 3 - d) + std::to_string(3 + d),
		        "Middlebury 2006, view3 from views " + std::to_string(3 - d) + " and " +
		                std::to_string(3 + d),
		        "view%d.png", 3 - d, 3 + d, d);
		sets.push_back(std::move(set));
	}
	std::erase_if(sets, [](const EvalSet &s) { return s.cases.empty(); });
	return sets;
}

namespace {

cv::Mat toGrey(const cv::Mat &bgr)
{
	cv::Mat g;
	cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
	return g;
}

/// (1 - t) A + t B.
class BlendMethod : public Method
{
public:
	std::string name() const override { return "blend"; }
	core::Result<void> prepare(const cv::Mat &a, const cv::Mat &b) override
	{
		a_ = a;
		b_ = b;
		return {};
	}
	core::Result<cv::Mat> render(double t) override
	{
		cv::Mat out;
		cv::addWeighted(a_, 1.0 - t, b_, t, 0.0, out);
		return out;
	}

private:
	cv::Mat a_, b_;
};

/// The optical-flow peers: flow in both directions, combined into the flows
/// from the middle back to each image by the linear approximation of Super
/// SloMo (Jiang et al., CVPR 2018, eq. 4),
///   F_t->A = -(1 - t) t F_A->B + t^2 F_B->A,
///   F_t->B = (1 - t)^2 F_A->B - t (1 - t) F_B->A,
/// then backward warping of both images and (1 - t, t) blending. With
/// Combination::OneWay each side uses its own flow only (F_t->A = -t F_A->B,
/// F_t->B = -(1 - t) F_B->A), the rule this evaluation used first.
class FlowPeer : public Method
{
public:
	enum class Kind { Dis, Farneback, DeepFlow, TvL1 };
	enum class Combination { Both, OneWay };
	FlowPeer(Kind kind, Combination combination) : kind_(kind), combination_(combination) {}
	std::string name() const override
	{
		static const char *const names[] = { "dis", "farneback", "deepflow", "tvl1" };
		return std::string(names[static_cast<int>(kind_)]) +
		       (combination_ == Combination::OneWay ? "-oneway" : "");
	}

	core::Result<void> prepare(const cv::Mat &a, const cv::Mat &b) override
	{
		a_ = a;
		b_ = b;
		const cv::Mat ga = toGrey(a), gb = toGrey(b);
		flowAB_ = flow(ga, gb);
		flowBA_ = flow(gb, ga);
		return {};
	}

	core::Result<cv::Mat> render(double t) override
	{
		cv::Mat toA, toB;
		if (combination_ == Combination::Both) {
			cv::addWeighted(flowAB_, -(1.0 - t) * t, flowBA_, t * t, 0.0, toA);
			cv::addWeighted(flowAB_, (1.0 - t) * (1.0 - t), flowBA_, -t * (1.0 - t),
			                0.0, toB);
		} else {
			toA = flowAB_ * -t;
			toB = flowBA_ * -(1.0 - t);
		}
		cv::Mat wa = warp(a_, toA), wb = warp(b_, toB);
		cv::Mat out;
		cv::addWeighted(wa, 1.0 - t, wb, t, 0.0, out);
		return out;
	}

private:
	cv::Mat flow(const cv::Mat &from, const cv::Mat &to) const
	{
		cv::Mat f;
		switch (kind_) {
		case Kind::Dis:
			cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM)
			        ->calc(from, to, f);
			break;
		case Kind::Farneback:
			cv::calcOpticalFlowFarneback(from, to, f, 0.5, 5, 15, 5, 7, 1.5, 0);
			break;
		case Kind::DeepFlow:
			cv::optflow::createOptFlow_DeepFlow()->calc(from, to, f);
			break;
		case Kind::TvL1:
			cv::optflow::createOptFlow_DualTVL1()->calc(from, to, f);
			break;
		}
		return f;
	}

	/// \p image read at p + \p flow(p) for every pixel p of the output.
	static cv::Mat warp(const cv::Mat &image, const cv::Mat &flow)
	{
		cv::Mat map(flow.size(), CV_32FC2);
		for (int y = 0; y < flow.rows; ++y) {
			const cv::Vec2f *f = flow.ptr<cv::Vec2f>(y);
			cv::Vec2f *m = map.ptr<cv::Vec2f>(y);
			for (int x = 0; x < flow.cols; ++x)
				m[x] = cv::Vec2f(static_cast<float>(x) + f[x][0],
				                 static_cast<float>(y) + f[x][1]);
		}
		cv::Mat out;
		cv::remap(image, out, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
		return out;
	}

	Kind kind_;
	Combination combination_;
	cv::Mat a_, b_, flowAB_, flowBA_;
};

/// A solver preset rendered by the CPU renderer of ch. 5.
class SolverMethod : public Method
{
public:
	explicit SolverMethod(std::unique_ptr<core::CorrespondenceSolver> solver)
	    : solver_(std::move(solver))
	{}
	std::string name() const override
	{
		return std::string(core::presetName(solver_->options().preset));
	}
	core::Result<void> prepare(const cv::Mat &a, const cv::Mat &b) override
	{
		a_ = a;
		b_ = b;
		auto fields = solver_->solve(a, b);
		if (!fields)
			return std::unexpected(fields.error());
		fields_ = std::move(*fields);
		return {};
	}
	core::Result<cv::Mat> render(double t) override
	{
		return effects::interpolatePair(a_, b_, fields_.flowAToB, fields_.flowBToA,
		                                fields_.validA, fields_.validB,
		                                static_cast<float>(t));
	}

private:
	std::unique_ptr<core::CorrespondenceSolver> solver_;
	cv::Mat a_, b_;
	core::FieldPair fields_;
};

} // namespace

std::vector<std::string> knownMethodNames()
{
#if TS_HAVE_AVFILTER
	return { "blend",        "dis",        "farneback", "deepflow", "tvl1",
		 "minterpolate", "perceptual", "hybrid",    "flow" };
#else
	return { "blend", "dis", "farneback", "deepflow", "tvl1", "perceptual", "hybrid", "flow" };
#endif
}

core::Result<std::unique_ptr<Method>> makeMethod(const std::string &name,
                                                 const std::vector<std::string> &set)
{
	if (name == "blend")
		return std::make_unique<BlendMethod>();
	static const std::pair<const char *, FlowPeer::Kind> flows[] = {
		{ "dis", FlowPeer::Kind::Dis },
		{ "farneback", FlowPeer::Kind::Farneback },
		{ "deepflow", FlowPeer::Kind::DeepFlow },
		{ "tvl1", FlowPeer::Kind::TvL1 },
	};
	for (const auto &[flowName, kind] : flows) {
		if (name == flowName)
			return std::make_unique<FlowPeer>(kind, FlowPeer::Combination::Both);
		if (name == std::string(flowName) + "-oneway")
			return std::make_unique<FlowPeer>(kind, FlowPeer::Combination::OneWay);
	}
#if TS_HAVE_AVFILTER
	if (name == "minterpolate")
		return makeMinterpolatePeer();
#endif
	auto preset = core::parsePreset(name);
	if (!preset) {
		return core::makeError(
		        core::ErrorCode::InvalidArgument,
		        "unknown method '" + name + "' (choose " + join(knownMethodNames()) +
		                (name == "minterpolate" ? "; minterpolate needs a build with "
		                                          "FFmpeg's libavfilter"
		                                        : "") +
		                ")");
	}
	auto options = solverOptions(name, set);
	if (!options)
		return std::unexpected(options.error());
	auto solver = core::CorrespondenceSolver::create(*options);
	if (!solver)
		return std::unexpected(solver.error());
	return std::make_unique<SolverMethod>(std::move(*solver));
}

} // namespace timeslice::app
