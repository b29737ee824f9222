// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The images and fields of a lattice: frames read from the take, fields
// loaded from the take's field cache or solved into it.
//
// Solving is resumable and shareable. Each pair is solved under its lease
// (field_cache.h), so processes that solve one take at once skip what
// another is solving and come back to it, and a killed solve leaves
// complete entries only: running it again solves what is missing. The
// fields are content-addressed by both images' bytes and every solver
// option, so they are found again whatever the lattice, the order of the
// work or the number of jobs was.
#pragma once

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/field_cache.h"
#include "timeslice/core/lattice.h"
#include "timeslice/core/result.h"
#include "timeslice/core/solver.h"
#include "timeslice/core/take.h"

namespace timeslice::core {

/// \brief A pair of lattice nodes, the smaller id first (Lattice::edges()).
using NodePair = std::pair<std::size_t, std::size_t>;

/// \brief The field cache folder of take \p takeDir: <take>/fields.
std::filesystem::path fieldCachePath(const std::filesystem::path &takeDir);

/// \brief Where one pair stands in the cache.
struct PairStatus {
	NodePair pair;
	FieldKey key;
	EntryState state = EntryState::Missing;
};

/// \brief Progress of LatticeFields::solve().
struct SolveProgress {
	std::size_t done = 0; ///< Pairs in the cache now (of those asked for).
	std::size_t total = 0; ///< Pairs asked for.
	std::size_t solved = 0; ///< Pairs this call solved so far.
	double elapsedS = 0; ///< Since the call began.
};

/// \brief Called after every pair (from the worker that finished it, one
/// at a time); returning false stops the solve after the pairs in flight
/// (ErrorCode::Cancelled).
using SolveProgressCallback = std::function<bool(const SolveProgress &)>;

/// \brief What LatticeFields::solve() did.
struct SolveSummary {
	std::size_t pairs = 0; ///< Pairs asked for.
	std::size_t cached = 0; ///< Already in the cache when the call began (and whole).
	std::size_t solved = 0; ///< Solved by this call.
	std::size_t elsewhere = 0; ///< Solved meanwhile by another process.
	std::size_t corrupt = 0; ///< Cached entries that failed their check and were solved again.
	double seconds = 0; ///< Wall time of the call.
	/// Measured solver time per megapixel of one image (both directions of
	/// a pair), seconds; 0 when nothing was solved.
	double secondsPerMegapixel = 0;
};

/// \brief Measured solve rates of a cache, per preset (<cache>/rates.json):
/// what --dry-run estimates with.
struct SolveRate {
	double secondsPerMegapixel = 0;
	std::size_t pairs = 0; ///< Pairs the rate was measured on.
};

/// \brief The rate recorded for \p preset in the cache at \p cacheDir, if any.
std::optional<SolveRate> loadSolveRate(const std::filesystem::path &cacheDir,
                                       std::string_view preset);
/// \brief Records \p rate for \p preset (atomic write; the last writer wins).
Result<void> saveSolveRate(const std::filesystem::path &cacheDir, std::string_view preset,
                           const SolveRate &rate);

/// \brief A deterministic share of \p pairs: shard \p index of \p count,
/// balanced by \p costs (one per pair): pairs in order of decreasing cost
/// (ties: the order given) each go to the shard with the least cost so
/// far (ties: the lowest index). Every pair is in exactly one shard.
/// \retval ErrorCode::InvalidArgument index >= count, count == 0, or the
///         sizes differ.
Result<std::vector<NodePair>> shardPairs(const std::vector<NodePair> &pairs,
                                         const std::vector<double> &costs, std::size_t index,
                                         std::size_t count);

/// \brief The images and fields of one lattice of one take.
/// \context Every member may be called from several threads at once.
class LatticeFields
{
public:
	/// \brief Binds \p lattice (built from \p take) to \p cache and a
	/// solver with \p options. \p take and \p lattice must outlive this.
	/// \retval ErrorCode::InvalidArgument The options do not validate.
	static Result<LatticeFields> create(const TakeReader &take, const Lattice &lattice,
	                                    FieldCache cache, const SolverOptions &options);

	/// \brief Node \p node's frame as 8-bit BGR (Bayer demosaiced).
	/// \retval ErrorCode::IoError, ErrorCode::InvalidData The frame store
	///         cannot be read or a packet does not decode (the message
	///         names the file and frame).
	Result<cv::Mat> image(std::size_t node) const;

	/// \brief The cache key of the pair (min(a, b), max(a, b)).
	/// \retval As image().
	Result<FieldKey> key(std::size_t a, std::size_t b) const;

	/// \brief The fields between nodes \p a and \p b, oriented from \p a
	/// (flowAToB maps a's grid into b), from the cache, or solved and
	/// stored when \p solveMissing (waiting for another process that holds
	/// the pair's lease). A cached entry that fails its check is removed
	/// and solved again when \p solveMissing.
	/// \retval ErrorCode::NotFound Missing and !solveMissing: the message
	///         names the pair (cameras and frames) and its key.
	/// \retval ErrorCode::InvalidData A corrupt entry and !solveMissing:
	///         the message names the file.
	Result<FieldPair> fields(std::size_t a, std::size_t b, bool solveMissing) const;

	/// \brief Where each pair stands, from the cache alone (no solving).
	Result<std::vector<PairStatus>> status(const std::vector<NodePair> &pairs) const;

	/// \brief Solves every pair of \p pairs that the cache lacks, with
	/// \p jobs pairs at once, each under its lease; pairs another process
	/// is solving are waited for at the end. Cached entries are checked
	/// (load()) and corrupt ones solved again. The cache's content does not
	/// depend on \p jobs or on the order.
	/// \retval ErrorCode::Cancelled \p progress returned false (every pair
	///         finished so far is stored).
	/// \retval Otherwise the first pair's error (reading a frame, solving,
	///         storing); pairs finished before are kept.
	Result<SolveSummary> solve(const std::vector<NodePair> &pairs, int jobs,
	                           const SolveProgressCallback &progress = {}) const;

	/// \brief A one-line name of a pair for messages: "cam2#14 - cam3#14".
	std::string describe(const NodePair &pair) const;

	const SolverOptions &options() const;
	const FieldCache &cache() const;

private:
	struct State;
	explicit LatticeFields(std::shared_ptr<State> state) : state_(std::move(state)) {}
	Result<FieldPair> solveOne(const NodePair &pair, const FieldKey &key,
	                           double *solveSeconds) const;
	std::shared_ptr<State> state_;
};

} // namespace timeslice::core
