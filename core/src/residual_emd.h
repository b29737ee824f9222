// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

// The transportation solver behind the Compass operator's EMD (edglets.cpp)
// and earthMoversDistance(): header-only, as the Compass kernel calls it per
// pixel and orientation.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

namespace timeslice::core::edglet_detail {

/// Most palette colours, so most bins of an EMD.
constexpr int kMaxPalette = 64;
// Residual masses below this (half-disc mass is 1) count as zero.
constexpr double kMassEpsilon = 1e-7;

/// Exact EMD of a residual r = a - b (sum 0) under a metric ground distance:
/// positive bins supply, negative bins demand, and the transportation problem
/// between them is solved exactly. At most two supplies or two demands have
/// closed forms; otherwise the matrix-minimum greedy flow is improved by
/// cancelling negative cycles of the residual graph until none is left, which
/// is the optimality condition of min-cost flow.
class ResidualEmd
{
public:
	/// Splits the residual into supply and demand bins and their cost matrix.
	/// \return true when the exact EMD is closed-form (at most two supplies
	/// or two demands), false when it needs the transportation solver.
	bool split(const double *r, const int *bins, int count, const float *dist, int n)
	{
		s_ = d_ = 0;
		for (int q = 0; q < count; ++q) {
			if (r[q] > kMassEpsilon) {
				supplyBins_[s_] = bins[q];
				supply_[s_++] = r[q];
			} else if (r[q] < -kMassEpsilon) {
				demandBins_[d_] = bins[q];
				demand_[d_++] = -r[q];
			}
		}
		for (int i = 0; i < s_; ++i) {
			const float *row = dist + supplyBins_[i] * n;
			for (int j = 0; j < d_; ++j)
				cost_[i * d_ + j] = row[demandBins_[j]];
		}
		greedyDone_ = false;
		return s_ <= 2 || d_ <= 2;
	}

	/// Exact EMD of the last split.
	double exact()
	{
		const int s = s_, d = d_;
		if (s == 0 || d == 0)
			return 0.0;
		double work = 0.0;
		if (s == 1) {
			for (int j = 0; j < d; ++j)
				work += demand_[j] * cost_[j];
			return work;
		}
		if (d == 1) {
			for (int i = 0; i < s; ++i)
				work += supply_[i] * cost_[i];
			return work;
		}
		if (s == 2)
			return twoSources(supply_[0], demand_.data(), d, cost_.data(),
			                  cost_.data() + d, 1);
		if (d == 2)
			return twoSources(demand_[0], supply_.data(), s, cost_.data(),
			                  cost_.data() + 1, 2);
		if (!greedyDone_)
			greedy();
		cancelNegativeCycles();
		for (int k = 0; k < s * d; ++k)
			work += flow_[k] * cost_[k];
		return work;
	}

	/// Cheap bounds on the EMD of the last split. Below: every supply must at
	/// least reach its nearest demand (and every demand its nearest supply).
	/// Above: no unit of mass travels further than its farthest partner.
	std::pair<double, double> cheapBounds()
	{
		const int s = s_, d = d_;
		double rowLower = 0.0, colLower = 0.0, rowUpper = 0.0, colUpper = 0.0;
		for (int j = 0; j < d; ++j)
			colMin_[j] = colMax_[j] = cost_[j];
		for (int i = 0; i < s; ++i) {
			double lo = cost_[i * d], hi = lo;
			for (int j = 0; j < d; ++j) {
				const double c = cost_[i * d + j];
				lo = std::min(lo, c);
				hi = std::max(hi, c);
				colMin_[j] = std::min(colMin_[j], c);
				colMax_[j] = std::max(colMax_[j], c);
			}
			rowLower += supply_[i] * lo;
			rowUpper += supply_[i] * hi;
		}
		for (int j = 0; j < d; ++j) {
			colLower += demand_[j] * colMin_[j];
			colUpper += demand_[j] * colMax_[j];
		}
		return { std::max(rowLower, colLower), std::min(rowUpper, colUpper) };
	}

	/// Upper bound on the EMD of the last split: the cost of the greedy
	/// (matrix-minimum) flow, which is feasible and the solver's start.
	double greedyUpper()
	{
		if (!greedyDone_)
			greedy();
		double upper = 0.0;
		for (int k = 0; k < s_ * d_; ++k)
			upper += flow_[k] * cost_[k];
		return upper;
	}

	/// Exact EMD of a residual (split then solved).
	double operator()(const double *r, const int *bins, int count, const float *dist, int n)
	{
		split(r, bins, count, dist, n);
		return exact();
	}

private:
	/// Sorts `count` indices by increasing key, ties by index.
	template <typename Key> void sortIndices(int *index, int count, Key key)
	{
		for (int k = 0; k < count; ++k)
			index[k] = k;
		auto less = [&](int p, int q) {
			return key(p) < key(q) || (key(p) == key(q) && p < q);
		};
		if (count > 24) {
			std::sort(index, index + count, less);
			return;
		}
		for (int k = 1; k < count; ++k) {
			const int v = index[k];
			int m = k;
			for (; m > 0 && less(v, index[m - 1]); --m)
				index[m] = index[m - 1];
			index[m] = v;
		}
	}

	/// Matrix-minimum rule: visit the cells by increasing cost (ties by
	/// index) and saturate each as far as its row and column allow.
	void greedy()
	{
		const int s = s_, d = d_;
		std::copy_n(supply_.begin(), s, left_.begin());
		std::copy_n(demand_.begin(), d, right_.begin());
		std::fill_n(flow_.begin(), s * d, 0.0);
		sortIndices(order_.data(), s * d, [&](int k) { return cost_[k]; });
		double supplied = 0.0, demanded = 0.0;
		for (int i = 0; i < s; ++i)
			supplied += supply_[i];
		for (int j = 0; j < d; ++j)
			demanded += demand_[j];
		double remaining = std::min(supplied, demanded);
		for (int t = 0; t < s * d && remaining > kMassEpsilon; ++t) {
			const int k = order_[t];
			const int i = k / d, j = k % d;
			const double x = std::min(left_[i], right_[j]);
			if (x <= kMassEpsilon)
				continue;
			flow_[k] = x;
			left_[i] -= x;
			right_[j] -= x;
			remaining -= x;
		}
		greedyDone_ = true;
	}

	/// Bellman-Ford from a virtual root on the residual graph (supply i ->
	/// demand j at c_ij, always open; j -> i at -c_ij where flow > 0). A
	/// relaxation in round V means a negative cycle: push flow around it and
	/// repeat.
	void cancelNegativeCycles()
	{
		const int s = s_, d = d_;
		const int nodes = s + d; // supplies 0..s-1, demands s..s+d-1
		constexpr double kImprove = 1e-12;
		constexpr double kFlowFloor = kMassEpsilon * 1e-3;
		// Each cancellation strictly lowers the cost; the cap only guards
		// against floating-point livelock.
		for (int pass = 0; pass < 8 * nodes * nodes; ++pass) {
			std::fill_n(dist_.begin(), nodes, 0.0);
			std::fill_n(pred_.begin(), nodes, -1);
			int last = -1;
			for (int round = 0; round < nodes; ++round) {
				last = -1;
				for (int i = 0; i < s; ++i)
					for (int j = 0; j < d; ++j) {
						const double c = cost_[i * d + j];
						if (dist_[i] + c < dist_[s + j] - kImprove) {
							dist_[s + j] = dist_[i] + c;
							pred_[s + j] = i;
							last = s + j;
						}
						if (flow_[i * d + j] > kFlowFloor &&
						    dist_[s + j] - c < dist_[i] - kImprove) {
							dist_[i] = dist_[s + j] - c;
							pred_[i] = s + j;
							last = i;
						}
					}
				if (last < 0)
					return;
			}
			// `last` was relaxed in round V: walking V predecessors back
			// lands on the cycle.
			int v = last;
			for (int k = 0; k < nodes && v >= 0; ++k)
				v = pred_[v];
			if (v < 0)
				return;
			// Bottleneck over the reverse edges only; forward edges are
			// uncapacitated.
			double bottleneck = std::numeric_limits<double>::infinity();
			int u = v;
			do {
				const int p = pred_[u];
				if (u < s) // p (demand) -> u (supply): reverse edge
					bottleneck = std::min(bottleneck, flow_[u * d + (p - s)]);
				u = p;
			} while (u != v);
			if (!(bottleneck > 0.0) ||
			    bottleneck == std::numeric_limits<double>::infinity())
				return;
			u = v;
			do {
				const int p = pred_[u];
				if (u < s)
					flow_[u * d + (p - s)] -= bottleneck;
				else
					flow_[p * d + (u - s)] += bottleneck;
				u = p;
			} while (u != v);
		}
	}

	/// Exact transport from two sources (first of mass `first`, the other
	/// supplying the rest) to `m` sinks: with x_j sent from the first source
	/// the cost is sum b_j c2_j + sum x_j (c1_j - c2_j), a fractional
	/// knapsack solved by filling the sinks in increasing c1_j - c2_j.
	double twoSources(double first, const double *sinks, int m, const double *c1,
	                  const double *c2, int costStride)
	{
		auto delta = [&](int j) { return c1[j * costStride] - c2[j * costStride]; };
		sortIndices(order_.data(), m, delta);
		double work = 0.0;
		for (int j = 0; j < m; ++j)
			work += sinks[j] * c2[j * costStride];
		double left = first;
		for (int t = 0; t < m && left > 0.0; ++t) {
			const int j = order_[t];
			const double x = std::min(left, sinks[j]);
			work += x * delta(j);
			left -= x;
		}
		return work;
	}

	static constexpr int kCells = (kMaxPalette / 2) * (kMaxPalette / 2);
	int s_ = 0, d_ = 0;
	bool greedyDone_ = false;
	std::array<int, kMaxPalette> supplyBins_ {}, demandBins_ {}, pred_ {};
	std::array<double, kMaxPalette> supply_ {}, demand_ {}, left_ {}, right_ {}, dist_ {},
	        colMin_ {}, colMax_ {};
	std::array<double, kCells> cost_ {}, flow_ {};
	std::array<int, kCells> order_ {};
};

} // namespace timeslice::core::edglet_detail
