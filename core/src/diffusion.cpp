// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/diffusion.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace timeslice::core {

Validation DiffusionOptions::validate() const
{
	Validation v;
	auto invalid = [&v](const std::string &what) {
		v.validity = Validity::Invalid;
		v.message += (v.message.empty() ? "" : "; ") + what;
	};
	if (iterations < 0)
		invalid("iterations must be >= 0");
	if (!(timeStep > 0.0 && timeStep <= 0.25))
		invalid("timeStep must be in (0, 0.25]");
	if (!(kappaField > 0.0) || !std::isfinite(kappaField))
		invalid("kappaField must be > 0");
	if (!(kappaImage > 0.0) || !std::isfinite(kappaImage))
		invalid("kappaImage must be > 0");
	if (levels < 1 || levels > 8)
		invalid("levels must be in [1, 8]");
	return v;
}

namespace {

/// One pyramid level of the 2-channel field, split into planes so the inner
/// loops run over contiguous floats.
struct PyramidLevel {
	cv::Mat u, v; ///< CV_32F field components.
	cv::Mat grey; ///< CV_32F guide image.
	cv::Mat known; ///< CV_8U, 1 where the value is defined.
};

/// Rows per stripe of the parallel loop: a fixed partition, so the work a
/// thread does never depends on how many threads there are.
constexpr int kStripeRows = 32;

// The two inner loops are built for AVX2 and for any x86-64, chosen at load
// time by an ifunc resolver. ThreadSanitizer instruments that resolver, and
// the dynamic loader runs it before TSan's runtime is up (every program
// crashed at start-up), so a TSan build keeps one version.
#if defined(__SANITIZE_THREAD__)
#define TS_CLONES
#else
#define TS_CLONES __attribute__((target_clones("avx2", "default")))
#endif

/// Fluxes across n edges joining pixels a[x] and b[x] (two field planes and
/// the guide): f = g(s) (d_b - d_a) with s^2 = min(|d_b - d_a|^2 / kf^2,
/// (I_b - I_a)^2 / ki^2), g(s) = 1 / (1 + s^2). Taking the min of the two
/// normalised squared gradients is the min of the gradients, and it leaves a
/// single division per edge.
TS_CLONES void edgeFluxes(const float *__restrict au, const float *__restrict av,
                          const float *__restrict ag, const float *__restrict bu,
                          const float *__restrict bv, const float *__restrict bg,
                          float *__restrict fu, float *__restrict fv, int n, float invKf2,
                          float invKi2)
{
	for (int x = 0; x < n; ++x) {
		const float du = bu[x] - au[x], dv = bv[x] - av[x], di = bg[x] - ag[x];
		const float s2 = std::min((du * du + dv * dv) * invKf2, di * di * invKi2);
		const float g = 1.0f / (1.0f + s2);
		fu[x] = g * du;
		fv[x] = g * dv;
	}
}

/// One explicit step of one row of one plane: out = c + dt * (net flux), the
/// horizontal fluxes h padded by one zero at each end.
TS_CLONES void updateRow(const float *__restrict c, const float *__restrict h,
                         const float *__restrict up, const float *__restrict down,
                         float *__restrict out, int cols, float dt)
{
	for (int x = 0; x < cols; ++x)
		out[x] = c[x] + dt * ((h[x + 1] - h[x]) + (down[x] - up[x]));
}

/// Runs [x0, x1) of held pixels per row, restored after every step.
struct HeldRuns {
	std::vector<int> first; ///< Row y's runs are runs[first[y] .. first[y + 1]).
	std::vector<cv::Vec2i> runs;
};

HeldRuns heldRuns(const cv::Mat &held)
{
	HeldRuns h;
	h.first.reserve(held.rows + 1);
	for (int y = 0; y < held.rows; ++y) {
		h.first.push_back(int(h.runs.size()));
		const uchar *row = held.ptr<uchar>(y);
		for (int x = 0; x < held.cols;) {
			if (!row[x]) {
				++x;
				continue;
			}
			int end = x + 1;
			while (end < held.cols && row[end])
				++end;
			h.runs.emplace_back(x, end);
			x = end;
		}
	}
	h.first.push_back(int(h.runs.size()));
	return h;
}

/// Explicit Perona-Malik steps on the planes (u, v) guided by grey, with the
/// pixels of \p held kept at their values. Jacobi updates (double buffered):
/// each step reads the previous one only. Every edge's flux is computed once
/// per row pair and used, with opposite signs, by both of its pixels; a stripe
/// recomputes the edge above its first row with the same function on the same
/// values, so the result is bitwise the same however stripes meet threads.
/// Each stripe only works on the columns spanned by its free pixels: held
/// pixels never change, so both buffers already hold them (at the coarse
/// fill levels most pixels are held).
void diffuse(cv::Mat &u, cv::Mat &v, const cv::Mat &grey, const cv::Mat &held, int iterations,
             const DiffusionOptions &options)
{
	if (iterations <= 0)
		return;
	const int rows = u.rows, cols = u.cols;
	const float invKf2 = float(1.0 / (options.kappaField * options.kappaField));
	const float invKi2 = float(1.0 / (options.kappaImage * options.kappaImage));
	const float dt = float(options.timeStep);
	const HeldRuns hold = heldRuns(held);
	const int stripes = (rows + kStripeRows - 1) / kStripeRows;
	// Columns [first, last] of each stripe's free pixels; first > last: none.
	std::vector<cv::Vec2i> span(stripes, cv::Vec2i(cols, -1));
	for (int y = 0; y < rows; ++y) {
		const uchar *row = held.ptr<uchar>(y);
		cv::Vec2i &sp = span[y / kStripeRows];
		int x = 0;
		while (x < cols && row[x])
			++x;
		if (x == cols)
			continue;
		int last = cols - 1;
		while (row[last])
			--last;
		sp[0] = std::min(sp[0], x);
		sp[1] = std::max(sp[1], last);
	}
	cv::Mat u2 = u.clone(), v2 = v.clone();
	cv::Mat *srcU = &u, *srcV = &v, *dstU = &u2, *dstV = &v2;
	for (int it = 0; it < iterations; ++it) {
		const cv::Mat &su = *srcU, &sv = *srcV;
		cv::Mat &du = *dstU, &dv = *dstV;
		cv::parallel_for_(cv::Range(0, stripes), [&](const cv::Range &range) {
			// Horizontal fluxes h[x + 1] of the edge (x, x + 1), zero at both
			// ends (no flux across the image border), and the vertical fluxes
			// above / below a row.
			std::vector<float> buffer(6 * size_t(cols + 1), 0.0f);
			float *hu = buffer.data(), *hv = hu + (cols + 1);
			float *upU = hv + (cols + 1), *upV = upU + (cols + 1);
			float *downU = upV + (cols + 1), *downV = downU + (cols + 1);
			for (int stripe = range.start; stripe < range.end; ++stripe) {
				const int x0 = span[stripe][0], x1 = span[stripe][1] + 1;
				if (x0 >= x1)
					continue;
				const int n = x1 - x0;
				// Horizontal edges touching [x0, x1), within the image.
				const int e0 = std::max(x0 - 1, 0), e1 = std::min(x1, cols - 1);
				const int y0 = stripe * kStripeRows;
				const int y1 = std::min(rows, y0 + kStripeRows);
				auto vertical = [&](int y, float *fu, float *fv) {
					if (y < 0 || y + 1 >= rows) {
						std::fill(fu + x0, fu + x1, 0.0f);
						std::fill(fv + x0, fv + x1, 0.0f);
						return;
					}
					edgeFluxes(su.ptr<float>(y) + x0, sv.ptr<float>(y) + x0,
					           grey.ptr<float>(y) + x0,
					           su.ptr<float>(y + 1) + x0,
					           sv.ptr<float>(y + 1) + x0,
					           grey.ptr<float>(y + 1) + x0, fu + x0, fv + x0, n,
					           invKf2, invKi2);
				};
				vertical(y0 - 1, upU, upV);
				for (int y = y0; y < y1; ++y) {
					const float *cu = su.ptr<float>(y), *cv = sv.ptr<float>(y);
					const float *cg = grey.ptr<float>(y);
					vertical(y, downU, downV);
					hu[0] = hv[0] = hu[cols] = hv[cols] = 0.0f;
					if (e1 > e0)
						edgeFluxes(cu + e0, cv + e0, cg + e0, cu + e0 + 1,
						           cv + e0 + 1, cg + e0 + 1, hu + e0 + 1,
						           hv + e0 + 1, e1 - e0, invKf2, invKi2);
					float *ou = du.ptr<float>(y), *ov = dv.ptr<float>(y);
					updateRow(cu + x0, hu + x0, upU + x0, downU + x0, ou + x0,
					          n, dt);
					updateRow(cv + x0, hv + x0, upV + x0, downV + x0, ov + x0,
					          n, dt);
					for (int r = hold.first[y]; r < hold.first[y + 1]; ++r) {
						const int a = std::max(hold.runs[r][0], x0);
						const int b = std::min(hold.runs[r][1], x1);
						if (a < b) {
							std::copy(cu + a, cu + b, ou + a);
							std::copy(cv + a, cv + b, ov + a);
						}
					}
					std::swap(upU, downU);
					std::swap(upV, downV);
				}
			}
		});
		std::swap(srcU, dstU);
		std::swap(srcV, dstV);
	}
	if (srcU != &u) {
		srcU->copyTo(u);
		srcV->copyTo(v);
	}
}

/// Fills the unknown pixels of the coarsest level by growing the known region
/// one 4-neighbour ring at a time, each new pixel taking the mean of its
/// known neighbours. Returns false when nothing is known.
bool growFill(PyramidLevel &level)
{
	const int rows = level.u.rows, cols = level.u.cols;
	if (cv::countNonZero(level.known) == 0)
		return false;
	cv::Mat known = level.known.clone();
	std::vector<cv::Point> ring;
	std::vector<cv::Vec2f> values;
	for (;;) {
		ring.clear();
		values.clear();
		for (int y = 0; y < rows; ++y)
			for (int x = 0; x < cols; ++x) {
				if (known.at<uchar>(y, x))
					continue;
				float su = 0.0f, sv = 0.0f;
				int n = 0;
				const cv::Point around[4] = {
					{ x - 1, y }, { x + 1, y }, { x, y - 1 }, { x, y + 1 }
				};
				for (const cv::Point &q : around)
					if (q.x >= 0 && q.y >= 0 && q.x < cols && q.y < rows &&
					    known.at<uchar>(q)) {
						su += level.u.at<float>(q);
						sv += level.v.at<float>(q);
						++n;
					}
				if (n) {
					ring.emplace_back(x, y);
					values.emplace_back(su / n, sv / n);
				}
			}
		if (ring.empty())
			return true;
		for (size_t i = 0; i < ring.size(); ++i) {
			level.u.at<float>(ring[i]) = values[i][0];
			level.v.at<float>(ring[i]) = values[i][1];
			known.at<uchar>(ring[i]) = 1;
		}
	}
}

/// The next coarser level: each pixel averages the 2x2 block it covers
/// (clipped at odd borders); the field only over the block's known pixels,
/// unknown if there are none.
PyramidLevel downsample(const PyramidLevel &fine)
{
	const cv::Size size((fine.u.cols + 1) / 2, (fine.u.rows + 1) / 2);
	PyramidLevel coarse;
	coarse.u.create(size, CV_32F);
	coarse.v.create(size, CV_32F);
	coarse.grey.create(size, CV_32F);
	coarse.known.create(size, CV_8U);
	cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range &range) {
		for (int y = range.start; y < range.end; ++y) {
			const int fy0 = 2 * y, fy1 = std::min(2 * y + 1, fine.u.rows - 1);
			float *u = coarse.u.ptr<float>(y), *v = coarse.v.ptr<float>(y);
			float *g = coarse.grey.ptr<float>(y);
			uchar *k = coarse.known.ptr<uchar>(y);
			for (int x = 0; x < size.width; ++x) {
				const int fx0 = 2 * x, fx1 = std::min(2 * x + 1, fine.u.cols - 1);
				float su = 0.0f, sv = 0.0f, sg = 0.0f;
				int n = 0, m = 0;
				for (int fy = fy0; fy <= fy1; ++fy) {
					const float *fu = fine.u.ptr<float>(fy),
					            *fv = fine.v.ptr<float>(fy);
					const float *fg = fine.grey.ptr<float>(fy);
					const uchar *fk = fine.known.ptr<uchar>(fy);
					for (int fx = fx0; fx <= fx1; ++fx) {
						sg += fg[fx];
						++m;
						if (fk[fx]) {
							su += fu[fx];
							sv += fv[fx];
							++n;
						}
					}
				}
				u[x] = n ? su / float(n) : 0.0f;
				v[x] = n ? sv / float(n) : 0.0f;
				g[x] = sg / float(m);
				k[x] = n > 0;
			}
		}
	});
	return coarse;
}

/// Gives the unknown pixels of \p fine the bilinear interpolation of the
/// (filled) coarser level, pixel centres aligned as in cv::resize.
void fillFromCoarser(PyramidLevel &fine, const PyramidLevel &coarse)
{
	const int cw = coarse.u.cols, ch = coarse.u.rows;
	const float sx = float(cw) / float(fine.u.cols), sy = float(ch) / float(fine.u.rows);
	cv::parallel_for_(cv::Range(0, fine.u.rows), [&](const cv::Range &range) {
		for (int y = range.start; y < range.end; ++y) {
			const uchar *k = fine.known.ptr<uchar>(y);
			float *u = fine.u.ptr<float>(y), *v = fine.v.ptr<float>(y);
			const float cy = std::clamp((y + 0.5f) * sy - 0.5f, 0.0f, float(ch - 1));
			const int y0 = std::min(int(cy), ch - 1), y1 = std::min(y0 + 1, ch - 1);
			const float wy = cy - float(y0);
			const float *u0 = coarse.u.ptr<float>(y0), *u1 = coarse.u.ptr<float>(y1);
			const float *v0 = coarse.v.ptr<float>(y0), *v1 = coarse.v.ptr<float>(y1);
			for (int x = 0; x < fine.u.cols; ++x) {
				if (k[x])
					continue;
				const float cx =
				        std::clamp((x + 0.5f) * sx - 0.5f, 0.0f, float(cw - 1));
				const int x0 = std::min(int(cx), cw - 1),
				          x1 = std::min(x0 + 1, cw - 1);
				const float wx = cx - float(x0);
				auto lerp = [&](const float *r0, const float *r1) {
					const float top = r0[x0] + wx * (r0[x1] - r0[x0]);
					const float bottom = r1[x0] + wx * (r1[x1] - r1[x0]);
					return top + wy * (bottom - top);
				};
				u[x] = lerp(u0, u1);
				v[x] = lerp(v0, v1);
			}
		}
	});
}

Result<void> checkInputs(const cv::Mat &flow, const cv::Mat &image, const cv::Mat &fixed,
                         const cv::Mat &known)
{
	if (flow.empty() || flow.type() != CV_32FC2)
		return makeError(ErrorCode::InvalidArgument,
		                 "diffuseField: flow must be a non-empty CV_32FC2 matrix");
	if (image.size() != flow.size() || (image.type() != CV_8UC3 && image.type() != CV_8UC1))
		return makeError(
		        ErrorCode::InvalidArgument,
		        "diffuseField: image must be CV_8UC3 or CV_8UC1 of the flow's size");
	for (const auto &[mask, name] : { std::pair { &fixed, "fixed" }, { &known, "known" } })
		if (!mask->empty() && (mask->size() != flow.size() || mask->type() != CV_8UC1))
			return makeError(ErrorCode::InvalidArgument,
			                 std::string("diffuseField: ") + name +
			                         " must be empty or CV_8UC1 of the flow's size");
	return {};
}

} // namespace

Result<cv::Mat> diffuseField(const cv::Mat &flow, const cv::Mat &image, const cv::Mat &fixed,
                             const cv::Mat &known, const DiffusionOptions &options)
{
	try {
		const DiffusionOptions &opts = options;
		const Validation validation = opts.validate();
		if (!validation.ok())
			return makeError(ErrorCode::InvalidArgument,
			                 "diffuseField: " + validation.message);
		if (auto ok = checkInputs(flow, image, fixed, known); !ok)
			return std::unexpected(ok.error());

		// One pass: split the field into planes, mark the defined pixels (known,
		// or fixed, which supplies a boundary value; and finite) and the held
		// ones (fixed and defined), zero the undefined values, and make the
		// guide's grey (BT.601 weights, kept in float).
		const cv::Size size = flow.size();
		PyramidLevel full;
		full.u.create(size, CV_32F);
		full.v.create(size, CV_32F);
		full.grey.create(size, CV_32F);
		full.known.create(size, CV_8U);
		cv::Mat held(size, CV_8U);
		std::vector<int> definedInRow(size.height);
		cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range &range) {
			for (int y = range.start; y < range.end; ++y) {
				const float *f = flow.ptr<float>(y);
				const uchar *k = known.empty() ? nullptr : known.ptr<uchar>(y);
				const uchar *fx = fixed.empty() ? nullptr : fixed.ptr<uchar>(y);
				const uchar *im = image.ptr<uchar>(y);
				float *u = full.u.ptr<float>(y), *v = full.v.ptr<float>(y);
				float *g = full.grey.ptr<float>(y);
				uchar *d = full.known.ptr<uchar>(y), *h = held.ptr<uchar>(y);
				int count = 0;
				for (int x = 0; x < size.width; ++x) {
					const bool isFixed = fx && fx[x];
					const bool def = (!k || k[x] || isFixed) &&
					                 std::isfinite(f[2 * x]) &&
					                 std::isfinite(f[2 * x + 1]);
					u[x] = def ? f[2 * x] : 0.0f;
					v[x] = def ? f[2 * x + 1] : 0.0f;
					d[x] = def;
					h[x] = def && isFixed;
					count += def;
				}
				if (image.channels() == 3)
					for (int x = 0; x < size.width; ++x)
						g[x] = 0.114f * im[3 * x] + 0.587f * im[3 * x + 1] +
						       0.299f * im[3 * x + 2];
				else
					for (int x = 0; x < size.width; ++x)
						g[x] = im[x];
				definedInRow[y] = count;
			}
		});
		size_t definedCount = 0;
		for (int c : definedInRow)
			definedCount += size_t(c);
		if (definedCount == 0)
			return cv::Mat(cv::Mat::zeros(size, CV_32FC2));

		if (definedCount < full.known.total()) {
			std::vector<PyramidLevel> pyramid;
			pyramid.push_back(full);
			for (int l = 1; l < opts.levels; ++l) {
				if (pyramid.back().u.rows < 2 && pyramid.back().u.cols < 2)
					break;
				pyramid.push_back(downsample(pyramid.back()));
			}
			growFill(pyramid.back());
			// Coarse to fine: unknown pixels start from the coarser fill; at the
			// coarse levels they then diffuse with the known pixels held.
			for (int l = int(pyramid.size()) - 2; l >= 0; --l) {
				fillFromCoarser(pyramid[l], pyramid[l + 1]);
				if (l > 0)
					diffuse(pyramid[l].u, pyramid[l].v, pyramid[l].grey,
					        pyramid[l].known, opts.iterations, opts);
			}
		}

		diffuse(full.u, full.v, full.grey, held, opts.iterations, opts);
		cv::Mat out(size, CV_32FC2);
		cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range &range) {
			for (int y = range.start; y < range.end; ++y) {
				const float *u = full.u.ptr<float>(y), *v = full.v.ptr<float>(y);
				float *o = out.ptr<float>(y);
				for (int x = 0; x < size.width; ++x) {
					o[2 * x] = u[x];
					o[2 * x + 1] = v[x];
				}
			}
		});
		return out;
	} catch (const cv::Exception &e) {
		return makeError(ErrorCode::InvalidArgument,
		                 std::string("diffuseField: OpenCV: ") + e.what());
	} catch (const std::bad_alloc &) {
		return makeError(ErrorCode::InvalidArgument, "diffuseField: out of memory");
	}
}

} // namespace timeslice::core
