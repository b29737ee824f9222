// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The field cache: the solved correspondence fields of a take, on disk,
// addressed by their content, shared by several processes and machines.
//
// A cache is a folder:
//
//   <dir>/<hex[0:2]>/<hex>.exr     one solved pair (both directions and both
//                                  validity masks), written once, atomically
//   <dir>/<hex[0:2]>/<hex>.lease   JSON {host, pid, owner, started, boot,
//                                  pid_namespace}: a solve of <hex> is running;
//                                  its mtime is the holder's heartbeat
//   <dir>/<hex[0:2]>/<hex>.*.tmp-* transient files (a field being written, a
//                                  lease being broken); left behind only by a
//                                  killed process, swept when old
//
// <hex> is the pair's FieldKey: XXH3-128 over a format tag, both images'
// digests and the solver's and the constraints' signatures, so a field is
// found again only for the very same inputs and options, and a change to
// any of them solves anew (old entries are simply no longer asked for).
//
// An entry is an OpenEXR file (OpenImageIO, lossless ZIP) of six FLOAT
// channels on A's pixel grid (A and B have one size):
//
//   ab.u, ab.v   flow A -> B in pixels, NaN where invalid (FieldPair::flowAToB)
//   a.valid      FieldPair::validA, the byte value (0 or 255) as a float
//   ba.u, ba.v   flow B -> A (FieldPair::flowBToA)
//   b.valid      FieldPair::validB
//
// and the string attributes "timeslice:format" (the format tag),
// "timeslice:key" (the hex key), "timeslice:checksum" (XXH3-64 of the
// size, the pixels and the caller's attributes, 16 hex digits) and one
// "timeslice:attr:<name>" per caller attribute. Nothing that depends on the
// run (time, host, thread count) is written: OpenImageIO's DateTime (EXR
// capDate), which it would set to the time of writing, is written empty.
// The same pair stored twice, on any machine with the same OpenEXR and
// zlib, gives the same bytes.
//
// Several writers may solve one take at once: a writer first takes the
// key's lease (tryLease), checks contains() again (another writer may have
// finished meanwhile), solves, stores and releases. A field appears under
// its real name only by rename(2) of a complete, fsync'd file, so a writer
// killed at any moment leaves either the whole field or none of it.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"
#include "timeslice/core/solver.h"

namespace timeslice::core {

namespace internal {
class FieldCacheState;
struct LeaseRecord;

/// The suffix a temporary file written by process \p pid of this machine
/// carries (".tmp-HOST-TAG-PID-N"), from which sweepTemporaries() judges
/// whether its writer is gone. Exposed for tests.
std::string temporarySuffixOf(long pid, unsigned long serial);
} // namespace internal

/// \brief XXH3-128 digest of one image: its dimensions, its OpenCV type
/// and its pixel bytes, row by row (padding between rows excluded).
///
/// A frame takes part in several pairs of a take's lattice; hashing it
/// once and passing the digest to fieldKey() saves hashing it again.
struct ImageDigest {
	std::array<std::uint8_t, 16> bytes {}; ///< Canonical (big-endian) XXH128 bytes.

	bool operator==(const ImageDigest &) const = default;
};

/// \brief Content address of one solved pair: 32 lowercase hex digits.
struct FieldKey {
	std::string hex;

	bool operator==(const FieldKey &) const = default;
	auto operator<=>(const FieldKey &) const = default;
};

/// \brief Digest of \p image (any type, any number of dimensions; a
/// non-continuous view hashes like its continuous copy).
/// \context Thread-safe.
ImageDigest imageDigest(const cv::Mat &image);

/// \brief The key of the pair (A, B) solved with the given signatures.
///
/// XXH3-128 over "timeslice.field-cache.key.v1", A's digest, B's digest,
/// then each signature preceded by its length (64-bit little-endian), so
/// no two different inputs share their bytes. The order of the images
/// matters: key(A, B) != key(B, A).
/// \param[in] solverSignature describeSolverOptions() of the solver's options.
/// \param[in] constraintsSignature Any text that changes whenever the user's
///            constraints of the pair change (empty for none).
/// \context Thread-safe.
FieldKey fieldKey(const ImageDigest &a, const ImageDigest &b, std::string_view solverSignature,
                  std::string_view constraintsSignature);

/// \brief fieldKey(imageDigest(a), imageDigest(b), ...).
/// \context Thread-safe.
FieldKey fieldKey(const cv::Mat &a, const cv::Mat &b, std::string_view solverSignature,
                  std::string_view constraintsSignature);

/// \brief Checks that \p hex is a key (32 lowercase hex digits), as a
/// report or a command line gives it.
/// \retval ErrorCode::InvalidArgument It is not; the message quotes it.
Result<FieldKey> parseFieldKey(std::string_view hex);

/// \brief Where a pair stands, from the cache folder alone.
enum class EntryState {
	Done, ///< Its field file is present.
	Running, ///< No field yet, but a live lease: some process is solving it.
	Missing, ///< Neither (a stale lease counts as none).
};

/// \brief Timing of leases and of the sweep of temporary files.
struct FieldCacheOptions {
	/// A lease whose heartbeat (its file's mtime) is older than this is
	/// stale and may be taken over. The clocks of machines sharing the
	/// folder must agree to well within it.
	std::chrono::milliseconds leaseTimeout { 60000 };
	/// How often a held lease's mtime is renewed; at most half the timeout.
	std::chrono::milliseconds heartbeatInterval { 5000 };
	/// Temporary files (names containing ".tmp") older than this are left
	/// over by a killed process and removed by sweepTemporaries(), even
	/// where their writer cannot be judged (another machine). Writing
	/// one field takes well under a second, so an hour is generous even
	/// on a slow shared filesystem.
	std::chrono::milliseconds temporaryMaxAge { 3600000 };
	/// Whether open() calls sweepTemporaries().
	bool sweepOnOpen = true;

	/// \brief Invalid if a duration is not positive or the heartbeat
	/// interval exceeds half the lease timeout (a live holder would look
	/// stale between two beats). Changes nothing.
	Validation validate() const;
};

/// \brief A held lease on one key: the right to solve and store that pair
/// while other processes skip it. Move-only; released by the destructor.
///
/// While held, the cache's heartbeat thread renews the lease file's mtime
/// every FieldCacheOptions::heartbeatInterval. Releasing removes the file
/// if it is still this lease's (not one that has taken over since).
/// \context A lease is owned by one thread at a time; held() may be
///          called while the heartbeat runs.
class FieldLease
{
public:
	FieldLease(FieldLease &&other) noexcept = default;
	FieldLease &operator=(FieldLease &&other) noexcept;
	FieldLease(const FieldLease &) = delete;
	FieldLease &operator=(const FieldLease &) = delete;
	~FieldLease();

	/// \brief The key this lease is for.
	const FieldKey &key() const { return key_; }

	/// \brief False once the last heartbeat found the lease file gone or
	/// replaced: the holder missed its heartbeats for longer than the
	/// timeout and another process took the lease over. The field may
	/// still be stored (it is the same field), but the work is now done
	/// twice. Also false after release().
	bool held() const;

	/// \brief Releases now (the destructor does the same); idempotent.
	void release();

private:
	friend class FieldCache;
	FieldLease(std::shared_ptr<internal::FieldCacheState> state,
	           std::shared_ptr<internal::LeaseRecord> record, FieldKey key);

	std::shared_ptr<internal::FieldCacheState> state_;
	std::shared_ptr<internal::LeaseRecord> record_;
	FieldKey key_;
};

/// \brief The on-disk field cache of a take (see the top of this file).
///
/// A FieldCache is a handle: copies share one state (options, held leases,
/// the heartbeat thread), which lives until the last copy and the last
/// lease taken through it are gone.
/// \context Every member may be called from several threads at once, on one
///          object or on copies. A fork()ed child must not use (or destroy)
///          a cache of its parent. More generally, fork() without exec() in
///          a process that has read or written any EXR file deadlocks the
///          child in OpenEXR's thread pool (its threads are not forked):
///          start solve workers with exec (posix_spawn), not bare fork().
class FieldCache
{
public:
	/// \brief Opens the cache in \p dir, creating the folder if needed, and
	/// sweeps old temporary files if \p options say so.
	/// \retval ErrorCode::InvalidArgument \p options do not validate.
	/// \retval ErrorCode::IoError The folder cannot be created or written.
	static Result<FieldCache> open(const std::filesystem::path &dir,
	                               const FieldCacheOptions &options = {});

	/// \brief The cache folder.
	const std::filesystem::path &dir() const;

	/// \brief The options the cache was opened with.
	const FieldCacheOptions &options() const;

	/// \brief <dir>/<hex[0:2]>/<hex>.exr; empty if \p key is not a key.
	std::filesystem::path entryPath(const FieldKey &key) const;

	/// \brief <dir>/<hex[0:2]>/<hex>.lease; empty if \p key is not a key.
	std::filesystem::path leasePath(const FieldKey &key) const;

	/// \brief Whether the field file exists (its content is not checked:
	/// load() does that). False for an invalid key.
	bool contains(const FieldKey &key) const;

	/// \brief Done, Running or Missing, from the folder alone (an invalid
	/// key is Missing).
	EntryState state(const FieldKey &key) const;

	/// \brief Reads the pair stored under \p key, bit for bit as stored
	/// (NaN included).
	/// \retval ErrorCode::NotFound No field under \p key.
	/// \retval ErrorCode::InvalidData The file does not read as a field, has
	///         other channels, holds another key or fails its checksum (a
	///         corrupt or truncated file); the message names the file. remove()
	///         it and solve the pair again.
	/// \retval ErrorCode::IoError The file exists but cannot be read.
	/// \retval ErrorCode::InvalidArgument \p key is not a key.
	Result<FieldPair> load(const FieldKey &key) const;

	/// \brief The caller attributes stored with \p key's field. Reads the
	/// header only: the key is checked, the checksum is not.
	/// \retval ErrorCode::NotFound, ErrorCode::InvalidData, ErrorCode::IoError,
	///         ErrorCode::InvalidArgument As load().
	Result<std::map<std::string, std::string>> attributes(const FieldKey &key) const;

	/// \brief Stores \p fields under \p key, atomically: written to a
	/// temporary file in the entry's folder, fsync'd, then renamed into
	/// place (replacing an existing entry of the key).
	///
	/// Works without a lease; writers that share the cache take the key's
	/// lease first so that each pair is solved once.
	/// \param[in] attributes Caller strings stored beside the field (take,
	///            cameras, frames, solver preset); names non-empty, neither
	///            names nor values may contain NUL. Nothing run-dependent
	///            belongs here if stores are to be byte-identical.
	/// \retval ErrorCode::InvalidArgument \p key is not a key; the flows are
	///         not CV_32FC2 or the masks not CV_8UC1 of one non-empty size;
	///         an attribute name is empty or a string contains NUL.
	/// \retval ErrorCode::IoError Writing failed; nothing is left under the
	///         real name, the message names it.
	Result<void> store(const FieldKey &key, const FieldPair &fields,
	                   const std::map<std::string, std::string> &attributes = {});

	/// \brief Removes \p key's field (a corrupt one, so that it is solved
	/// again). Removing an absent entry succeeds.
	/// \retval ErrorCode::InvalidArgument \p key is not a key.
	/// \retval ErrorCode::IoError The file exists and cannot be removed.
	Result<void> remove(const FieldKey &key);

	/// \brief Takes \p key's lease if no live holder has it.
	///
	/// The lease file is created with O_CREAT|O_EXCL. An existing lease is
	/// stale, and is taken over, when its heartbeat is older than
	/// FieldCacheOptions::leaseTimeout, or when its holder ran on this
	/// machine (same host name, boot and pid namespace) and its pid no
	/// longer exists. A stale lease is removed only by the one taker that
	/// holds its "<hex>.lease.tmp-break" file (also O_EXCL), after checking
	/// that it is still the file judged stale, so two takers cannot both
	/// win. An existing lease that does not parse (being written) is judged
	/// by its mtime alone.
	/// \param[in] owner Free text stored in the lease for reports (e.g.
	///            "solve take7 cam3-cam4").
	/// \return The lease, or std::nullopt if a live holder has it (this
	///         process included, from another thread or an earlier call).
	/// \retval ErrorCode::InvalidArgument \p key is not a key.
	/// \retval ErrorCode::IoError The lease file cannot be created or read.
	Result<std::optional<FieldLease>> tryLease(const FieldKey &key, std::string owner);

	/// \brief Removes temporary files ("*.tmp*" in the entry folders) that a
	/// killed writer or lease breaker left behind: at once where the writer
	/// was a process of this machine that is gone (its name says which), and
	/// otherwise once older than FieldCacheOptions::temporaryMaxAge, since a
	/// younger one may belong to a live writer on another machine. Also
	/// removes a stale lease beside a finished entry (its writer was killed
	/// after putting the entry in place).
	/// \return How many files were removed.
	/// \retval ErrorCode::IoError The folder cannot be listed.
	Result<std::size_t> sweepTemporaries();

private:
	explicit FieldCache(std::shared_ptr<internal::FieldCacheState> state);

	std::shared_ptr<internal::FieldCacheState> state_;
};

} // namespace timeslice::core
