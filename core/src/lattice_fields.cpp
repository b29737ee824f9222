// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/lattice_fields.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <numeric>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "io_internal.h"

namespace timeslice::core {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

/// How often a pair another process holds is looked at again.
constexpr auto kPollInterval = std::chrono::milliseconds(100);

double secondsSince(Clock::time_point start)
{
	return std::chrono::duration<double>(Clock::now() - start).count();
}

} // namespace

fs::path fieldCachePath(const fs::path &takeDir)
{
	return takeDir / "fields";
}

std::optional<SolveRate> loadSolveRate(const fs::path &cacheDir, std::string_view preset)
{
	bool ok = false;
	const std::string text = internal::readText(cacheDir / "rates.json", ok);
	if (!ok)
		return std::nullopt;
	try {
		const json j = json::parse(text);
		const json &entry = j.at("presets").at(std::string(preset));
		SolveRate rate { entry.at("seconds_per_megapixel").get<double>(),
			         entry.at("pairs").get<std::size_t>() };
		if (!(rate.secondsPerMegapixel > 0))
			return std::nullopt;
		return rate;
	} catch (const std::exception &) {
		return std::nullopt;
	}
}

Result<void> saveSolveRate(const fs::path &cacheDir, std::string_view preset, const SolveRate &rate)
{
	json j { { "format", "timeslice-solve-rates" },
		 { "version", 1 },
		 { "presets", json::object() } };
	bool ok = false;
	const std::string text = internal::readText(cacheDir / "rates.json", ok);
	if (ok) {
		try {
			const json old = json::parse(text);
			if (old.contains("presets") && old["presets"].is_object())
				j["presets"] = old["presets"];
		} catch (const std::exception &) {
			// An unreadable rates file is replaced.
		}
	}
	j["presets"][std::string(preset)] = { { "seconds_per_megapixel", rate.secondsPerMegapixel },
		                              { "pairs", rate.pairs } };
	return internal::writeTextAtomic(cacheDir / "rates.json", j.dump(2) + "\n");
}

Result<std::vector<NodePair>> shardPairs(const std::vector<NodePair> &pairs,
                                         const std::vector<double> &costs, std::size_t index,
                                         std::size_t count)
{
	if (count == 0 || index >= count)
		return makeError(ErrorCode::InvalidArgument, "shard " + std::to_string(index + 1) +
		                                                     "/" + std::to_string(count) +
		                                                     ": the shard must be 1 to " +
		                                                     std::to_string(count));
	if (costs.size() != pairs.size())
		return makeError(ErrorCode::InvalidArgument, "one cost per pair is needed");
	std::vector<std::size_t> order(pairs.size());
	std::iota(order.begin(), order.end(), 0);
	std::stable_sort(order.begin(), order.end(),
	                 [&](std::size_t a, std::size_t b) { return costs[a] > costs[b]; });
	std::vector<double> load(count, 0.0);
	std::vector<std::size_t> owner(pairs.size(), 0);
	for (std::size_t i : order) {
		const std::size_t lightest = static_cast<std::size_t>(
		        std::min_element(load.begin(), load.end()) - load.begin());
		owner[i] = lightest;
		load[lightest] += costs[i];
	}
	std::vector<NodePair> share;
	for (std::size_t i = 0; i < pairs.size(); ++i)
		if (owner[i] == index)
			share.push_back(pairs[i]);
	return share;
}

struct LatticeFields::State {
	const TakeReader *take = nullptr;
	const Lattice *lattice = nullptr;
	FieldCache cache;
	SolverOptions options;
	std::unique_ptr<CorrespondenceSolver> solver;
	std::string solverSignature;

	std::mutex mutex; ///< Guards digests.
	std::vector<std::optional<ImageDigest>> digests;

	explicit State(FieldCache c) : cache(std::move(c)) {}
};

Result<LatticeFields> LatticeFields::create(const TakeReader &take, const Lattice &lattice,
                                            FieldCache cache, const SolverOptions &options)
{
	auto solver = CorrespondenceSolver::create(options);
	if (!solver)
		return std::unexpected(solver.error());
	auto state = std::make_shared<State>(std::move(cache));
	state->take = &take;
	state->lattice = &lattice;
	state->options = (*solver)->options();
	state->solver = std::move(*solver);
	// describeSolverOptions() lists every option but not the preset, which
	// chooses the algorithm.
	state->solverSignature = "preset = " + std::string(presetName(state->options.preset)) +
	                         "\n" + describeSolverOptions(state->options);
	state->digests.resize(lattice.nodeCount());
	return LatticeFields(std::move(state));
}

const SolverOptions &LatticeFields::options() const
{
	return state_->options;
}

const FieldCache &LatticeFields::cache() const
{
	return state_->cache;
}

std::string LatticeFields::describe(const NodePair &pair) const
{
	const Lattice &lattice = *state_->lattice;
	auto name = [&](std::size_t id) {
		return lattice.cameras()[lattice.node(id).camera].id + "#" +
		       std::to_string(lattice.nodeFrame(id).sequence);
	};
	return name(pair.first) + " - " + name(pair.second);
}

Result<cv::Mat> LatticeFields::image(std::size_t node) const
{
	const Lattice &lattice = *state_->lattice;
	const LatticeCamera &camera = lattice.cameras()[lattice.node(node).camera];
	auto raw = state_->take->readFrameMat(camera.takeIndex, lattice.nodeFrame(node));
	if (!raw)
		return std::unexpected(raw.error());
	const TakeCamera &tc = state_->take->manifest().cameras[camera.takeIndex];
	return frameToBgr(tc.format, *raw);
}

Result<FieldKey> LatticeFields::key(std::size_t a, std::size_t b) const
{
	if (a > b)
		std::swap(a, b);
	ImageDigest digest[2];
	const std::size_t nodes[2] = { a, b };
	for (int i = 0; i < 2; ++i) {
		{
			const std::lock_guard lock(state_->mutex);
			if (state_->digests[nodes[i]]) {
				digest[i] = *state_->digests[nodes[i]];
				continue;
			}
		}
		auto img = image(nodes[i]);
		if (!img)
			return std::unexpected(img.error());
		digest[i] = imageDigest(*img);
		const std::lock_guard lock(state_->mutex);
		state_->digests[nodes[i]] = digest[i];
	}
	return fieldKey(digest[0], digest[1], state_->solverSignature, "");
}

Result<FieldPair> LatticeFields::solveOne(const NodePair &pair, const FieldKey &key,
                                          double *solveSeconds) const
{
	auto a = image(pair.first);
	if (!a)
		return std::unexpected(a.error());
	auto b = image(pair.second);
	if (!b)
		return std::unexpected(b.error());
	const auto start = Clock::now();
	auto fields = state_->solver->solve(*a, *b);
	if (!fields)
		return makeError(fields.error().code,
		                 describe(pair) + ": " + fields.error().message);
	if (solveSeconds)
		*solveSeconds = secondsSince(start);
	const Lattice &lattice = *state_->lattice;
	auto frameName = [&](std::size_t id) {
		return lattice.cameras()[lattice.node(id).camera].id + "#" +
		       std::to_string(lattice.nodeFrame(id).sequence);
	};
	const std::map<std::string, std::string> attributes {
		{ "take", state_->take->manifest().name },
		{ "a", frameName(pair.first) },
		{ "b", frameName(pair.second) },
		{ "preset", std::string(presetName(state_->options.preset)) },
	};
	if (auto stored = state_->cache.store(key, *fields, attributes); !stored)
		return std::unexpected(stored.error());
	return fields;
}

Result<FieldPair> LatticeFields::fields(std::size_t a, std::size_t b, bool solveMissing) const
{
	const bool swapped = a > b;
	const NodePair pair { std::min(a, b), std::max(a, b) };
	auto k = key(pair.first, pair.second);
	if (!k)
		return std::unexpected(k.error());
	auto orient = [&](FieldPair f) {
		if (swapped) {
			std::swap(f.flowAToB, f.flowBToA);
			std::swap(f.validA, f.validB);
		}
		return f;
	};
	for (;;) {
		auto loaded = state_->cache.load(*k);
		if (loaded)
			return orient(std::move(*loaded));
		if (loaded.error().code == ErrorCode::InvalidData) {
			if (!solveMissing)
				return std::unexpected(loaded.error());
			if (auto removed = state_->cache.remove(*k); !removed)
				return std::unexpected(removed.error());
		} else if (loaded.error().code != ErrorCode::NotFound) {
			return std::unexpected(loaded.error());
		}
		if (!solveMissing)
			return makeError(ErrorCode::NotFound,
			                 "the field of " + describe(pair) + " (key " + k->hex +
			                         ") is not in the cache " +
			                         state_->cache.dir().string() +
			                         "; run timeslice solve, or leave out --no-solve");
		auto lease = state_->cache.tryLease(*k, "field " + describe(pair));
		if (!lease)
			return std::unexpected(lease.error());
		if (!*lease) {
			// Another process is solving it: wait for its field.
			std::this_thread::sleep_for(kPollInterval);
			continue;
		}
		if (state_->cache.contains(*k))
			continue;
		auto solved = solveOne(pair, *k, nullptr);
		if (!solved)
			return std::unexpected(solved.error());
		return orient(std::move(*solved));
	}
}

Result<std::vector<PairStatus>> LatticeFields::status(const std::vector<NodePair> &pairs) const
{
	std::vector<PairStatus> out;
	out.reserve(pairs.size());
	for (const auto &p : pairs) {
		auto k = key(p.first, p.second);
		if (!k)
			return std::unexpected(k.error());
		out.push_back(PairStatus { p, *k, state_->cache.state(*k) });
	}
	return out;
}

Result<SolveSummary> LatticeFields::solve(const std::vector<NodePair> &pairs, int jobs,
                                          const SolveProgressCallback &progress) const
{
	const auto start = Clock::now();
	SolveSummary summary;
	summary.pairs = pairs.size();
	std::vector<FieldKey> keys;
	for (const auto &p : pairs) {
		auto k = key(p.first, p.second);
		if (!k)
			return std::unexpected(k.error());
		keys.push_back(*k);
	}

	std::mutex mutex; // Guards everything below and the progress callback.
	std::optional<Error> failure;
	bool cancelled = false;
	double solveSeconds = 0;
	double megapixels = 0;
	std::size_t done = 0;
	std::vector<std::size_t> deferred;

	// Pairs whose entry exists and loads count as cached; a corrupt one is
	// removed and solved again.
	std::vector<std::size_t> todo;
	for (std::size_t i = 0; i < pairs.size(); ++i) {
		if (!state_->cache.contains(keys[i])) {
			todo.push_back(i);
			continue;
		}
		auto loaded = state_->cache.load(keys[i]);
		if (loaded) {
			++summary.cached;
			continue;
		}
		if (loaded.error().code != ErrorCode::InvalidData)
			return std::unexpected(loaded.error());
		if (auto removed = state_->cache.remove(keys[i]); !removed)
			return std::unexpected(removed.error());
		++summary.corrupt;
		todo.push_back(i);
	}
	done = summary.cached;

	auto report = [&]() {
		// Called with the mutex held.
		if (progress && !cancelled &&
		    !progress(SolveProgress { done, pairs.size(), summary.solved,
		                              secondsSince(start) }))
			cancelled = true;
	};
	{
		const std::lock_guard lock(mutex);
		report();
	}

	// One attempt at pair i: false if another process holds it.
	auto attempt = [&](std::size_t i) -> bool {
		if (state_->cache.contains(keys[i])) {
			const std::lock_guard lock(mutex);
			++summary.elsewhere;
			++done;
			report();
			return true;
		}
		auto lease = state_->cache.tryLease(keys[i], "solve " + describe(pairs[i]));
		if (!lease) {
			const std::lock_guard lock(mutex);
			if (!failure)
				failure = lease.error();
			return true;
		}
		if (!*lease)
			return false;
		if (state_->cache.contains(keys[i])) {
			const std::lock_guard lock(mutex);
			++summary.elsewhere;
			++done;
			report();
			return true;
		}
		double seconds = 0;
		auto solved = solveOne(pairs[i], keys[i], &seconds);
		const std::lock_guard lock(mutex);
		if (!solved) {
			if (!failure)
				failure = solved.error();
			return true;
		}
		++summary.solved;
		++done;
		solveSeconds += seconds;
		megapixels += solved->flowAToB.total() * 1e-6;
		report();
		return true;
	};

	std::atomic<std::size_t> next { 0 };
	auto worker = [&]() {
		for (;;) {
			{
				const std::lock_guard lock(mutex);
				if (failure || cancelled)
					return;
			}
			const std::size_t n = next.fetch_add(1);
			if (n >= todo.size())
				return;
			if (!attempt(todo[n])) {
				const std::lock_guard lock(mutex);
				deferred.push_back(todo[n]);
			}
		}
	};
	const int threads = std::max(1, std::min<int>(jobs, static_cast<int>(todo.size())));
	std::vector<std::thread> pool;
	for (int t = 1; t < threads; ++t)
		pool.emplace_back(worker);
	worker();
	for (auto &t : pool)
		t.join();

	// Pairs another process was solving: wait for them, or take them over
	// when their holder is gone.
	std::sort(deferred.begin(), deferred.end());
	while (!deferred.empty() && !failure && !cancelled) {
		std::vector<std::size_t> still;
		for (std::size_t i : deferred)
			if (!attempt(i))
				still.push_back(i);
		deferred.swap(still);
		if (!deferred.empty())
			std::this_thread::sleep_for(kPollInterval);
	}

	summary.seconds = secondsSince(start);
	if (megapixels > 0)
		summary.secondsPerMegapixel = solveSeconds / megapixels;
	if (summary.solved > 0) {
		// The rate --dry-run estimates with; a failure to record it loses
		// nothing solved.
		(void)saveSolveRate(state_->cache.dir(), presetName(state_->options.preset),
		                    SolveRate { summary.secondsPerMegapixel, summary.solved });
	}
	if (failure)
		return std::unexpected(*failure);
	if (cancelled)
		return makeError(ErrorCode::Cancelled,
		                 "solve stopped after " + std::to_string(summary.solved) +
		                         " pairs; every finished pair is in the cache");
	return summary;
}

} // namespace timeslice::core
