// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/field_cache.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>
#include <fstream>
#include <limits>
#include <mutex>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include "timeslice/core/internal/file_io.h"

namespace timeslice::core {

namespace fs = std::filesystem;
using internal::writeAll;
using nlohmann::json;

namespace {

// Tags hashed first (keys, digests) or stored (files): changing how a key
// is derived or how an entry is laid out must change its tag, so that old
// entries are no longer asked for rather than misread.
constexpr std::string_view kKeyTag = "timeslice.field-cache.key.v1";
constexpr std::string_view kImageTag = "timeslice.field-cache.image.v1";
constexpr std::string_view kFormatTag = "timeslice.field-cache.v1";

constexpr const char *kFormatAttribute = "timeslice:format";
constexpr const char *kKeyAttribute = "timeslice:key";
constexpr const char *kChecksumAttribute = "timeslice:checksum";
constexpr std::string_view kCallerPrefix = "timeslice:attr:";

// Channel order of the pixel buffer that the checksum covers.
constexpr int kChannels = 6;
constexpr std::array<const char *, kChannels> kChannelNames = { "ab.u", "ab.v", "a.valid",
	                                                        "ba.u", "ba.v", "b.valid" };

constexpr std::size_t kKeyHexDigits = 32;
// A lease file is a few hundred bytes; anything beyond is not one of ours.
constexpr std::size_t kMaxLeaseBytes = 64 * 1024;
// Sanity bound on the size an entry's header claims: ZIP (zlib) expands
// by at most about 1032:1, so a header claiming more pixels than that
// allows from the file's size is corrupt (and must not drive allocation).
constexpr std::uintmax_t kMaxExpansion = 1100;
constexpr int kMaxSide = 1 << 16;
// Rounds of tryLease() before it concludes that others are busy with the key.
constexpr int kLeaseAttempts = 16;

// Names of temporary files: unique per process (pid), thread and call
// (counter), and per machine (host), since machines share the folder.
std::atomic<std::uint64_t> gTemporaryCounter { 0 };

std::string errnoText(int err)
{
	return std::system_category().message(err);
}

// ---------------------------------------------------------------- hashing

/// Streaming XXH3, 64 or 128 bits, with the framing that keys and
/// checksums use: integers as 8 little-endian bytes, strings preceded by
/// their length.
class Xxh3
{
public:
	enum class Width { Bits64, Bits128 };

	explicit Xxh3(Width width) : width_(width), state_(XXH3_createState())
	{
		if (!state_)
			throw std::bad_alloc();
		if (width_ == Width::Bits64)
			XXH3_64bits_reset(state_.get());
		else
			XXH3_128bits_reset(state_.get());
	}

	void bytes(const void *data, std::size_t size)
	{
		if (width_ == Width::Bits64)
			XXH3_64bits_update(state_.get(), data, size);
		else
			XXH3_128bits_update(state_.get(), data, size);
	}

	void u64(std::uint64_t value)
	{
		std::array<std::uint8_t, 8> le {};
		for (std::size_t i = 0; i < le.size(); ++i)
			le[i] = static_cast<std::uint8_t>(value >> (8 * i));
		bytes(le.data(), le.size());
	}

	void string(std::string_view text)
	{
		u64(text.size());
		bytes(text.data(), text.size());
	}

	XXH64_hash_t digest64() const { return XXH3_64bits_digest(state_.get()); }

	/// The canonical (big-endian) bytes of the 128-bit digest.
	std::array<std::uint8_t, 16> digest128() const
	{
		XXH128_canonical_t canonical;
		XXH128_canonicalFromHash(&canonical, XXH3_128bits_digest(state_.get()));
		std::array<std::uint8_t, 16> out {};
		std::memcpy(out.data(), canonical.digest, out.size());
		return out;
	}

private:
	struct Deleter {
		void operator()(XXH3_state_t *state) const { XXH3_freeState(state); }
	};
	Width width_;
	std::unique_ptr<XXH3_state_t, Deleter> state_;
};

std::string toHex(const std::uint8_t *bytes, std::size_t size)
{
	static constexpr char kDigits[] = "0123456789abcdef";
	std::string hex;
	hex.reserve(size * 2);
	for (std::size_t i = 0; i < size; ++i) {
		hex += kDigits[bytes[i] >> 4];
		hex += kDigits[bytes[i] & 15];
	}
	return hex;
}

std::string hex64(XXH64_hash_t hash)
{
	std::array<std::uint8_t, 8> bytes {};
	for (std::size_t i = 0; i < bytes.size(); ++i)
		bytes[i] = static_cast<std::uint8_t>(hash >> (8 * (7 - i)));
	return toHex(bytes.data(), bytes.size());
}

bool isKey(std::string_view hex)
{
	return hex.size() == kKeyHexDigits && std::all_of(hex.begin(), hex.end(), [](char c) {
		       return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
	       });
}

// The checksum of an entry: XXH3-64 over the size, the pixels (interleaved
// in kChannelNames order, float32 little-endian) and the caller's
// attributes (name and value each preceded by its length, in name order).
std::string entryChecksum(int width, int height, const std::vector<float> &pixels,
                          const std::map<std::string, std::string> &attributes)
{
	Xxh3 hash(Xxh3::Width::Bits64);
	hash.u64(static_cast<std::uint64_t>(width));
	hash.u64(static_cast<std::uint64_t>(height));
	if constexpr (std::endian::native == std::endian::little) {
		hash.bytes(pixels.data(), pixels.size() * sizeof(float));
	} else {
		std::vector<std::uint32_t> swapped(pixels.size());
		for (std::size_t i = 0; i < pixels.size(); ++i)
			swapped[i] = std::byteswap(std::bit_cast<std::uint32_t>(pixels[i]));
		hash.bytes(swapped.data(), swapped.size() * sizeof(float));
	}
	for (const auto &[name, value] : attributes) {
		hash.string(name);
		hash.string(value);
	}
	return hex64(hash.digest64());
}

// ---------------------------------------------------------- file helpers

// Reads a whole file; ENOENT is reported as NotFound.
Result<std::vector<unsigned char>> readWholeFile(const fs::path &path)
{
	const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		const int err = errno;
		if (err == ENOENT)
			return makeError(ErrorCode::NotFound, path.string() + ": no such file");
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot open (" + errnoText(err) + ")");
	}
	struct stat st = {};
	if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
		::close(fd);
		return makeError(ErrorCode::InvalidData, path.string() + ": not a regular file");
	}
	std::vector<unsigned char> bytes(static_cast<std::size_t>(st.st_size));
	std::size_t done = 0;
	while (done < bytes.size()) {
		const ssize_t n = ::read(fd, bytes.data() + done, bytes.size() - done);
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0) {
			const int err = errno;
			::close(fd);
			return makeError(ErrorCode::IoError,
			                 path.string() + ": cannot read (" + errnoText(err) + ")");
		}
		if (n == 0)
			break; // shrank while being read: what was read is checked below
		done += static_cast<std::size_t>(n);
	}
	::close(fd);
	bytes.resize(done);
	return bytes;
}

// Best effort: makes a rename in \p folder durable. Some filesystems refuse
// fsync on a folder; the file itself was already synced.
void syncFolder(const fs::path &folder)
{
	const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (fd >= 0) {
		::fsync(fd);
		::close(fd);
	}
}

Result<void> ensureFolder(const fs::path &folder)
{
	std::error_code ec;
	fs::create_directories(folder, ec);
	if (ec && !fs::is_directory(folder))
		return makeError(ErrorCode::IoError, folder.string() +
		                                             ": cannot create the folder (" +
		                                             ec.message() + ")");
	return {};
}

std::chrono::nanoseconds sinceEpoch(const struct timespec &t)
{
	return std::chrono::seconds(t.tv_sec) + std::chrono::nanoseconds(t.tv_nsec);
}

std::chrono::nanoseconds nowSinceEpoch()
{
	struct timespec t = {};
	::clock_gettime(CLOCK_REALTIME, &t);
	return sinceEpoch(t);
}

// ----------------------------------------------------- this process's identity

std::string firstLine(const char *path)
{
	std::ifstream in(path);
	std::string line;
	std::getline(in, line);
	return line;
}

/// Who holds a lease: the host name for people, and the boot and pid
/// namespace that make a pid meaningful (a pid is checked only where all
/// three match ours).
struct Identity {
	std::string host;
	std::string boot;
	std::string pidNamespace;
};

const Identity &identity()
{
	static const Identity id = [] {
		Identity i;
		std::array<char, 256> host {};
		if (::gethostname(host.data(), host.size() - 1) == 0)
			i.host = host.data();
		i.boot = firstLine("/proc/sys/kernel/random/boot_id");
		std::array<char, 128> ns {};
		const ssize_t n = ::readlink("/proc/self/ns/pid", ns.data(), ns.size() - 1);
		if (n > 0)
			i.pidNamespace.assign(ns.data(), static_cast<std::size_t>(n));
		return i;
	}();
	return id;
}

// The host name as it may appear in a file name.
std::string hostForFileName()
{
	std::string host = identity().host.empty() ? std::string("host") : identity().host;
	for (char &c : host)
		if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
		      c == '.' || c == '-'))
			c = '_';
	return host;
}

// Eight hex digits naming this boot and pid namespace, so that a
// temporary file's pid can be judged by a later process on the same machine.
const std::string &machineTag()
{
	static const std::string tag = [] {
		const std::string text = identity().boot + "/" + identity().pidNamespace;
		const auto h = static_cast<std::uint32_t>(XXH3_64bits(text.data(), text.size()));
		std::array<char, 9> hex {};
		std::snprintf(hex.data(), hex.size(), "%08x", h);
		return std::string(hex.data());
	}();
	return tag;
}

std::string temporarySuffix()
{
	return internal::temporarySuffixOf(
	        ::getpid(), gTemporaryCounter.fetch_add(1, std::memory_order_relaxed));
}

/// Whether the temporary file \p name was written by a process of this
/// machine that no longer runs (its pid is gone). False for any name this
/// process did not write in temporarySuffix()'s form, and for our own pid.
bool writerIsGone(const std::string &name)
{
	const std::size_t at = name.rfind(".tmp-");
	if (at == std::string::npos)
		return false;
	const std::string prefix = ".tmp-" + hostForFileName() + "-" + machineTag() + "-";
	if (name.compare(at, prefix.size(), prefix) != 0)
		return false;
	const std::string rest = name.substr(at + prefix.size());
	const std::size_t dash = rest.find('-');
	if (dash == 0 || dash == std::string::npos || dash > 9 ||
	    !std::all_of(rest.begin(), rest.begin() + static_cast<std::ptrdiff_t>(dash),
	                 [](char c) { return c >= '0' && c <= '9'; }))
		return false;
	const long pid = std::stol(rest.substr(0, dash));
	if (pid <= 0 || pid == ::getpid())
		return false;
	return ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
}

std::string utcNow()
{
	const std::time_t t = std::time(nullptr);
	std::tm tm {};
	::gmtime_r(&t, &tm);
	std::array<char, 32> text {};
	std::strftime(text.data(), text.size(), "%Y-%m-%dT%H:%M:%SZ", &tm);
	return text.data();
}

// ---------------------------------------------------------------- leases

/// What a lease file says, and the file's identity and heartbeat.
struct LeaseInfo {
	bool parsed = false; ///< The content is a lease object.
	std::string host, boot, pidNamespace, owner;
	long long pid = 0;
	dev_t dev = 0;
	ino_t ino = 0;
	struct timespec mtime = {};
};

bool sameMtime(const struct timespec &a, const struct timespec &b)
{
	return a.tv_sec == b.tv_sec && a.tv_nsec == b.tv_nsec;
}

/// Reads \p path's lease; std::nullopt if there is none (any more).
Result<std::optional<LeaseInfo>> readLease(const fs::path &path)
{
	const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		if (errno == ENOENT)
			return std::optional<LeaseInfo> {};
		return makeError(ErrorCode::IoError, path.string() + ": cannot read the lease (" +
		                                             errnoText(errno) + ")");
	}
	LeaseInfo info;
	struct stat st = {};
	if (::fstat(fd, &st) != 0) {
		const int err = errno;
		::close(fd);
		return makeError(ErrorCode::IoError, path.string() + ": cannot read the lease (" +
		                                             errnoText(err) + ")");
	}
	info.dev = st.st_dev;
	info.ino = st.st_ino;
	info.mtime = st.st_mtim;
	std::string text(
	        std::min<std::size_t>(static_cast<std::size_t>(st.st_size), kMaxLeaseBytes), '\0');
	std::size_t done = 0;
	while (done < text.size()) {
		const ssize_t n = ::read(fd, text.data() + done, text.size() - done);
		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0)
			break;
		done += static_cast<std::size_t>(n);
	}
	::close(fd);
	text.resize(done);
	const json doc = json::parse(text, nullptr, false);
	if (doc.is_object()) {
		const auto str = [&](const char *name) {
			const auto it = doc.find(name);
			return it != doc.end() && it->is_string() ? it->get<std::string>()
			                                          : std::string();
		};
		info.host = str("host");
		info.boot = str("boot");
		info.pidNamespace = str("pid_namespace");
		info.owner = str("owner");
		const auto pid = doc.find("pid");
		if (pid != doc.end() && pid->is_number_integer())
			info.pid = pid->get<long long>();
		info.parsed = true;
	}
	return std::optional<LeaseInfo>(std::move(info));
}

bool isStale(const LeaseInfo &lease, std::chrono::milliseconds timeout)
{
	// A heartbeat from the future (clock skew) counts as fresh.
	if (nowSinceEpoch() - sinceEpoch(lease.mtime) > timeout)
		return true;
	const Identity &me = identity();
	if (!lease.parsed || lease.pid <= 0 || lease.pid > std::numeric_limits<pid_t>::max() ||
	    lease.host.empty() || lease.host != me.host || lease.boot != me.boot ||
	    lease.pidNamespace != me.pidNamespace)
		return false;
	// EPERM: the process exists under another user.
	return ::kill(static_cast<pid_t>(lease.pid), 0) != 0 && errno == ESRCH;
}

} // namespace

// ------------------------------------------------------- internal state

namespace internal {

std::string temporarySuffixOf(long pid, unsigned long serial)
{
	return ".tmp-" + hostForFileName() + "-" + machineTag() + "-" + std::to_string(pid) + "-" +
	       std::to_string(serial);
}

/// One held lease: its file, kept open so that the heartbeat renews the
/// very file this lease created even if it has been moved.
struct LeaseRecord {
	fs::path path;
	int fd = -1;
	dev_t dev = 0;
	ino_t ino = 0;
	std::atomic<bool> held { true };

	LeaseRecord() = default;
	LeaseRecord(const LeaseRecord &) = delete;
	LeaseRecord &operator=(const LeaseRecord &) = delete;
	~LeaseRecord()
	{
		if (fd >= 0)
			::close(fd);
	}

	/// Whether \p path is still this lease's file.
	bool stillMine() const
	{
		struct stat st = {};
		return ::stat(path.c_str(), &st) == 0 && st.st_dev == dev && st.st_ino == ino;
	}
};

/// What the copies of one FieldCache share.
class FieldCacheState
{
public:
	FieldCacheState(fs::path dir, const FieldCacheOptions &options)
	    : dir_(std::move(dir)), options_(options)
	{}
	FieldCacheState(const FieldCacheState &) = delete;
	FieldCacheState &operator=(const FieldCacheState &) = delete;

	~FieldCacheState()
	{
		{
			std::lock_guard lock(mutex_);
			stopping_ = true;
		}
		wake_.notify_all();
		if (heartbeat_.joinable())
			heartbeat_.join();
	}

	const fs::path &dir() const { return dir_; }
	const FieldCacheOptions &options() const { return options_; }

	void add(std::shared_ptr<LeaseRecord> record)
	{
		std::lock_guard lock(mutex_);
		if (!heartbeat_.joinable())
			heartbeat_ = std::thread([this] { beat(); });
		leases_.push_back(std::move(record));
	}

	void remove(const LeaseRecord *record)
	{
		std::lock_guard lock(mutex_);
		std::erase_if(leases_, [&](const auto &r) { return r.get() == record; });
	}

private:
	void beat()
	{
		std::unique_lock lock(mutex_);
		while (!stopping_) {
			wake_.wait_for(lock, options_.heartbeatInterval, [&] { return stopping_; });
			if (stopping_)
				break;
			// Touched outside the lock (a shared filesystem may be slow);
			// the copies keep each record's descriptor open meanwhile.
			std::vector<std::shared_ptr<LeaseRecord>> leases = leases_;
			lock.unlock();
			for (const auto &record : leases) {
				::futimens(record->fd, nullptr);
				record->held = record->stillMine();
			}
			leases.clear();
			lock.lock();
		}
	}

	const fs::path dir_;
	const FieldCacheOptions options_;
	std::mutex mutex_;
	std::condition_variable wake_;
	bool stopping_ = false;
	std::vector<std::shared_ptr<LeaseRecord>> leases_;
	std::thread heartbeat_;
};

} // namespace internal

namespace {

enum class BreakResult {
	Broken, ///< The stale lease is gone: try to create ours.
	Changed, ///< The lease is not the one judged stale any more: judge again.
	Busy, ///< Another taker is breaking it right now.
};

/// Removes the lease at \p path judged stale as \p stale, under its breaker
/// file: only the taker that creates the breaker may remove the lease, and
/// only if it is still the same file with the same heartbeat.
Result<BreakResult> breakStale(const fs::path &path, const LeaseInfo &stale,
                               std::chrono::milliseconds timeout)
{
	const fs::path breaker = path.string() + ".tmp-break";
	const int fd = ::open(breaker.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
	if (fd < 0) {
		if (errno != EEXIST)
			return makeError(ErrorCode::IoError, breaker.string() +
			                                             ": cannot create (" +
			                                             errnoText(errno) + ")");
		struct stat st = {};
		if (::stat(breaker.c_str(), &st) != 0)
			return BreakResult::Changed;
		// A breaker is held for microseconds; an old one was left by a
		// taker killed in between.
		if (nowSinceEpoch() - sinceEpoch(st.st_mtim) > timeout) {
			::unlink(breaker.c_str());
			return BreakResult::Changed;
		}
		return BreakResult::Busy;
	}
	::close(fd);
	BreakResult result = BreakResult::Changed;
	auto now = readLease(path);
	if (now && *now && (*now)->dev == stale.dev && (*now)->ino == stale.ino &&
	    sameMtime((*now)->mtime, stale.mtime)) {
		if (::unlink(path.c_str()) == 0 || errno == ENOENT)
			result = BreakResult::Broken;
	}
	::unlink(breaker.c_str());
	if (!now)
		return std::unexpected(now.error());
	return result;
}

/// Creates the lease file with O_EXCL; nullptr if it exists.
Result<std::shared_ptr<internal::LeaseRecord>> createLease(const fs::path &path,
                                                           const std::string &owner)
{
	// Composed first: nothing may fail between creating the file and
	// handing it to its FieldLease (invalid UTF-8 in the owner is replaced).
	const Identity &me = identity();
	const json doc = { { "host", me.host }, { "pid", static_cast<long long>(::getpid()) },
		           { "owner", owner },  { "started", utcNow() },
		           { "boot", me.boot }, { "pid_namespace", me.pidNamespace } };
	const std::string text = doc.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
	auto record = std::make_shared<internal::LeaseRecord>();
	record->path = path;

	record->fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
	if (record->fd < 0) {
		if (errno == EEXIST)
			return std::shared_ptr<internal::LeaseRecord> {};
		return makeError(ErrorCode::IoError, path.string() + ": cannot create the lease (" +
		                                             errnoText(errno) + ")");
	}
	int err = 0;
	struct stat st = {};
	if (!writeAll(record->fd, reinterpret_cast<const std::uint8_t *>(text.data()), text.size(),
	              err) ||
	    ::fstat(record->fd, &st) != 0) {
		if (err == 0)
			err = errno;
		::unlink(path.c_str());
		return makeError(ErrorCode::IoError, path.string() + ": cannot write the lease (" +
		                                             errnoText(err) + ")");
	}
	record->dev = st.st_dev;
	record->ino = st.st_ino;
	return record;
}

Result<void> invalidKey(const FieldKey &key)
{
	return makeError(ErrorCode::InvalidArgument,
	                 "\"" + key.hex + "\" is not a field key (32 lowercase hex digits)");
}

// ------------------------------------------------------------ EXR coding

Result<void> checkFields(const FieldPair &f)
{
	const cv::Size size = f.flowAToB.size();
	const bool ok = !f.flowAToB.empty() && f.flowAToB.type() == CV_32FC2 &&
	                f.flowBToA.type() == CV_32FC2 && f.validA.type() == CV_8UC1 &&
	                f.validB.type() == CV_8UC1 && f.flowAToB.dims == 2 &&
	                f.flowBToA.dims == 2 && f.validA.dims == 2 && f.validB.dims == 2 &&
	                f.flowBToA.size() == size && f.validA.size() == size &&
	                f.validB.size() == size;
	if (!ok)
		return makeError(ErrorCode::InvalidArgument,
		                 "a cached pair needs two CV_32FC2 flows and two CV_8UC1 masks of "
		                 "one non-empty size");
	if (size.width > kMaxSide || size.height > kMaxSide)
		return makeError(ErrorCode::InvalidArgument, "a cached pair may be at most " +
		                                                     std::to_string(kMaxSide) +
		                                                     " pixels on a side");
	return {};
}

Result<void> checkAttributes(const std::map<std::string, std::string> &attributes)
{
	for (const auto &[name, value] : attributes) {
		if (name.empty() || name.find('\0') != std::string::npos ||
		    value.find('\0') != std::string::npos)
			return makeError(
			        ErrorCode::InvalidArgument,
			        "field cache attribute \"" + name +
			                "\": names must be non-empty, and neither names nor "
			                "values may contain NUL");
	}
	return {};
}

/// The pair interleaved in kChannelNames order (masks as their byte value).
std::vector<float> interleave(const FieldPair &f)
{
	const int width = f.flowAToB.cols, height = f.flowAToB.rows;
	std::vector<float> pixels(static_cast<std::size_t>(width) * height * kChannels);
	for (int y = 0; y < height; ++y) {
		const float *ab = f.flowAToB.ptr<float>(y);
		const float *ba = f.flowBToA.ptr<float>(y);
		const std::uint8_t *va = f.validA.ptr<std::uint8_t>(y);
		const std::uint8_t *vb = f.validB.ptr<std::uint8_t>(y);
		float *dst = pixels.data() + static_cast<std::size_t>(y) * width * kChannels;
		for (int x = 0; x < width; ++x, dst += kChannels) {
			// memcpy keeps every bit of a NaN (payload and sign).
			std::memcpy(dst, ab + 2 * x, 2 * sizeof(float));
			dst[2] = static_cast<float>(va[x]);
			std::memcpy(dst + 3, ba + 2 * x, 2 * sizeof(float));
			dst[5] = static_cast<float>(vb[x]);
		}
	}
	return pixels;
}

Result<std::vector<unsigned char>> encodeEntry(const FieldKey &key, int width, int height,
                                               const std::vector<float> &pixels,
                                               const std::map<std::string, std::string> &attributes)
{
	OIIO::ImageSpec spec(width, height, kChannels, OIIO::TypeDesc::FLOAT);
	spec.channelnames.assign(kChannelNames.begin(), kChannelNames.end());
	spec.attribute("compression", "zip"); // lossless; keeps every float bit
	// OpenImageIO stamps EXR files with the time of writing unless told
	// otherwise; an empty DateTime writes none, so equal fields give equal
	// bytes.
	spec.attribute("DateTime", "");
	spec.attribute(kFormatAttribute, std::string(kFormatTag));
	spec.attribute(kKeyAttribute, key.hex);
	spec.attribute(kChecksumAttribute, entryChecksum(width, height, pixels, attributes));
	for (const auto &[name, value] : attributes)
		spec.attribute(std::string(kCallerPrefix) + name, value);

	std::vector<unsigned char> bytes;
	OIIO::Filesystem::IOVecOutput proxy(bytes);
	// The name only picks the plugin: the bytes go to the proxy.
	auto out = OIIO::ImageOutput::create("field.exr", &proxy);
	if (!out)
		return makeError(ErrorCode::Unsupported, "this OpenImageIO cannot write OpenEXR (" +
		                                                 OIIO::geterror() + ")");
	if (!out->open("field.exr", spec) ||
	    !out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()) || !out->close())
		return makeError(ErrorCode::IoError, "cannot encode the field of key " + key.hex +
		                                             " (" + out->geterror() + ")");
	return bytes;
}

Result<void> writeFileAtomic(const fs::path &path, const std::vector<unsigned char> &bytes)
{
	const fs::path folder = path.parent_path();
	if (auto ok = ensureFolder(folder); !ok)
		return ok;
	fs::path temporary;
	int fd = -1;
	for (int attempt = 0; attempt < 8 && fd < 0; ++attempt) {
		temporary = path.string() + temporarySuffix();
		fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
		if (fd < 0 && errno != EEXIST)
			break;
	}
	if (fd < 0)
		return makeError(ErrorCode::IoError, path.string() +
		                                             ": cannot create a temporary file (" +
		                                             errnoText(errno) + ")");
	int err = 0;
	bool ok = writeAll(fd, bytes.data(), bytes.size(), err);
	if (ok && ::fsync(fd) != 0) {
		err = errno;
		ok = false;
	}
	if (::close(fd) != 0 && ok) {
		err = errno;
		ok = false;
	}
	if (ok && ::rename(temporary.c_str(), path.c_str()) != 0) {
		err = errno;
		ok = false;
	}
	if (!ok) {
		::unlink(temporary.c_str());
		return makeError(ErrorCode::IoError, path.string() + ": cannot write the field (" +
		                                             errnoText(err) + ")");
	}
	syncFolder(folder);
	return {};
}

/// An entry's header, checked: the right channels, format and key.
struct OpenedEntry {
	std::vector<unsigned char> bytes;
	std::unique_ptr<OIIO::Filesystem::IOMemReader> proxy;
	std::unique_ptr<OIIO::ImageInput> input;
	std::array<int, kChannels> fileChannel {}; ///< File channel of each kChannelNames entry.
	std::map<std::string, std::string> attributes; ///< The caller's.
	std::string checksum;
};

Result<OpenedEntry> openEntry(const fs::path &path, const FieldKey &key)
{
	auto bytes = readWholeFile(path);
	if (!bytes)
		return std::unexpected(bytes.error());
	auto bad = [&](const std::string &what) {
		return makeError(ErrorCode::InvalidData, path.string() + ": " + what);
	};
	if (bytes->empty())
		return bad("empty file (0 bytes), not a cached field");
	OpenedEntry entry;
	entry.bytes = std::move(*bytes);
	entry.proxy = std::make_unique<OIIO::Filesystem::IOMemReader>(entry.bytes.data(),
	                                                              entry.bytes.size());
	entry.input = OIIO::ImageInput::open(path.string(), nullptr, entry.proxy.get());
	if (!entry.input) {
		std::string detail = OIIO::geterror();
		return bad("not a readable OpenEXR field" +
		           (detail.empty() ? std::string() : " (" + detail + ")"));
	}
	const OIIO::ImageSpec &spec = entry.input->spec();
	if (spec.deep || spec.depth != 1 || spec.width < 1 || spec.height < 1 ||
	    spec.width > kMaxSide || spec.height > kMaxSide)
		return bad("not a cached field (bad image size " + std::to_string(spec.width) +
		           "x" + std::to_string(spec.height) + ")");
	const std::uintmax_t decoded =
	        static_cast<std::uintmax_t>(spec.width) * spec.height * kChannels * sizeof(float);
	if (decoded > kMaxExpansion * entry.bytes.size() + (1u << 20))
		return bad("corrupt header: " + std::to_string(spec.width) + "x" +
		           std::to_string(spec.height) + " pixels cannot fit in " +
		           std::to_string(entry.bytes.size()) + " bytes");
	bool channelsOk = spec.nchannels == kChannels && spec.format == OIIO::TypeDesc::FLOAT;
	for (const OIIO::TypeDesc &format : spec.channelformats)
		channelsOk = channelsOk && format == OIIO::TypeDesc::FLOAT;
	for (int c = 0; c < kChannels && channelsOk; ++c) {
		entry.fileChannel[static_cast<std::size_t>(c)] = -1;
		for (int f = 0; f < spec.nchannels; ++f)
			if (spec.channel_name(f) == kChannelNames[static_cast<std::size_t>(c)])
				entry.fileChannel[static_cast<std::size_t>(c)] = f;
		channelsOk = entry.fileChannel[static_cast<std::size_t>(c)] >= 0;
	}
	if (!channelsOk) {
		std::string names;
		for (int f = 0; f < spec.nchannels; ++f)
			names += std::string(f ? ", " : "") + std::string(spec.channel_name(f));
		return bad("not a cached field: expected six float channels ab.u, ab.v, a.valid, "
		           "ba.u, ba.v, b.valid, the file has " +
		           std::to_string(spec.nchannels) + " (" + names + ")");
	}
	const std::string format = spec.get_string_attribute(kFormatAttribute);
	if (format != kFormatTag)
		return bad("not a cached field of this format (format \"" + format +
		           "\", expected \"" + std::string(kFormatTag) + "\")");
	const std::string storedKey = spec.get_string_attribute(kKeyAttribute);
	if (storedKey != key.hex)
		return bad("holds the field of key \"" + storedKey + "\", not of " + key.hex);
	entry.checksum = spec.get_string_attribute(kChecksumAttribute);
	for (const OIIO::ParamValue &p : spec.extra_attribs) {
		const std::string name = p.name().string();
		if (name.starts_with(kCallerPrefix) && p.type() == OIIO::TypeDesc::STRING)
			entry.attributes[name.substr(kCallerPrefix.size())] = p.get_string();
	}
	return entry;
}

bool isByte(float value)
{
	return value >= 0.0f && value <= 255.0f && value == std::floor(value);
}

Result<FieldPair> decodeEntry(const fs::path &path, OpenedEntry &entry)
{
	OIIO::ImageInput &in = *entry.input;
	const int width = in.spec().width, height = in.spec().height;
	const std::size_t pixelCount = static_cast<std::size_t>(width) * height;
	std::vector<float> file(pixelCount * kChannels);
	if (!in.read_image(0, 0, 0, kChannels, OIIO::TypeDesc::FLOAT, file.data()) ||
	    in.has_error()) {
		const std::string detail = in.geterror();
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": truncated or corrupt field data" +
		                         (detail.empty() ? std::string() : " (" + detail + ")"));
	}
	in.close();
	in.geterror();
	std::vector<float> pixels(file.size());
	for (std::size_t p = 0; p < pixelCount; ++p)
		for (std::size_t c = 0; c < kChannels; ++c)
			std::memcpy(&pixels[p * kChannels + c],
			            &file[p * kChannels +
			                  static_cast<std::size_t>(entry.fileChannel[c])],
			            sizeof(float));
	const std::string checksum = entryChecksum(width, height, pixels, entry.attributes);
	if (checksum != entry.checksum)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": checksum mismatch (the file says \"" +
		                         entry.checksum + "\", its content gives " + checksum +
		                         "): corrupt field");

	FieldPair fields;
	fields.flowAToB.create(height, width, CV_32FC2);
	fields.flowBToA.create(height, width, CV_32FC2);
	fields.validA.create(height, width, CV_8UC1);
	fields.validB.create(height, width, CV_8UC1);
	for (int y = 0; y < height; ++y) {
		float *ab = fields.flowAToB.ptr<float>(y);
		float *ba = fields.flowBToA.ptr<float>(y);
		std::uint8_t *va = fields.validA.ptr<std::uint8_t>(y);
		std::uint8_t *vb = fields.validB.ptr<std::uint8_t>(y);
		const float *src = pixels.data() + static_cast<std::size_t>(y) * width * kChannels;
		for (int x = 0; x < width; ++x, src += kChannels) {
			std::memcpy(ab + 2 * x, src, 2 * sizeof(float));
			std::memcpy(ba + 2 * x, src + 3, 2 * sizeof(float));
			if (!isByte(src[2]) || !isByte(src[5]))
				return makeError(
				        ErrorCode::InvalidData,
				        path.string() +
				                ": a validity mask holds a value that is not "
				                "a byte");
			va[x] = static_cast<std::uint8_t>(src[2]);
			vb[x] = static_cast<std::uint8_t>(src[5]);
		}
	}
	return fields;
}

} // namespace

// ------------------------------------------------------------ public API

ImageDigest imageDigest(const cv::Mat &image)
{
	Xxh3 hash(Xxh3::Width::Bits128);
	hash.string(kImageTag);
	hash.u64(static_cast<std::uint64_t>(image.dims));
	for (int i = 0; i < image.dims; ++i)
		hash.u64(static_cast<std::uint64_t>(image.size[i]));
	hash.u64(static_cast<std::uint64_t>(image.type()));
	if (!image.empty()) {
		if (image.isContinuous()) {
			hash.bytes(image.data, image.total() * image.elemSize());
		} else if (image.dims == 2) {
			const std::size_t rowBytes =
			        static_cast<std::size_t>(image.cols) * image.elemSize();
			for (int y = 0; y < image.rows; ++y)
				hash.bytes(image.ptr(y), rowBytes);
		} else {
			const cv::Mat copy = image.clone();
			hash.bytes(copy.data, copy.total() * copy.elemSize());
		}
	}
	return ImageDigest { hash.digest128() };
}

FieldKey fieldKey(const ImageDigest &a, const ImageDigest &b, std::string_view solverSignature,
                  std::string_view constraintsSignature)
{
	Xxh3 hash(Xxh3::Width::Bits128);
	hash.string(kKeyTag);
	hash.bytes(a.bytes.data(), a.bytes.size());
	hash.bytes(b.bytes.data(), b.bytes.size());
	hash.string(solverSignature);
	hash.string(constraintsSignature);
	const auto bytes = hash.digest128();
	return FieldKey { toHex(bytes.data(), bytes.size()) };
}

FieldKey fieldKey(const cv::Mat &a, const cv::Mat &b, std::string_view solverSignature,
                  std::string_view constraintsSignature)
{
	return fieldKey(imageDigest(a), imageDigest(b), solverSignature, constraintsSignature);
}

Result<FieldKey> parseFieldKey(std::string_view hex)
{
	if (!isKey(hex))
		return std::unexpected(invalidKey(FieldKey { std::string(hex) }).error());
	return FieldKey { std::string(hex) };
}

Validation FieldCacheOptions::validate() const
{
	std::string problems;
	auto problem = [&](const std::string &text) {
		problems += (problems.empty() ? "" : "; ") + text;
	};
	if (leaseTimeout.count() <= 0)
		problem("leaseTimeout must be positive");
	if (heartbeatInterval.count() <= 0)
		problem("heartbeatInterval must be positive");
	else if (heartbeatInterval * 2 > leaseTimeout)
		problem("heartbeatInterval (" + std::to_string(heartbeatInterval.count()) +
		        " ms) must be at most half of leaseTimeout (" +
		        std::to_string(leaseTimeout.count()) + " ms)");
	if (temporaryMaxAge.count() <= 0)
		problem("temporaryMaxAge must be positive");
	if (problems.empty())
		return {};
	return Validation { Validity::Invalid, "field cache options: " + problems };
}

FieldLease::FieldLease(std::shared_ptr<internal::FieldCacheState> state,
                       std::shared_ptr<internal::LeaseRecord> record, FieldKey key)
    : state_(std::move(state)), record_(std::move(record)), key_(std::move(key))
{}

FieldLease &FieldLease::operator=(FieldLease &&other) noexcept
{
	if (this != &other) {
		release();
		state_ = std::move(other.state_);
		record_ = std::move(other.record_);
		key_ = std::move(other.key_);
	}
	return *this;
}

FieldLease::~FieldLease()
{
	release();
}

bool FieldLease::held() const
{
	return record_ && record_->held.load();
}

void FieldLease::release()
{
	if (!record_)
		return;
	state_->remove(record_.get());
	// Only this lease's own file: a lease that was taken over after missed
	// heartbeats belongs to its new holder.
	if (record_->stillMine())
		::unlink(record_->path.c_str());
	record_->held = false;
	record_.reset();
	state_.reset();
}

FieldCache::FieldCache(std::shared_ptr<internal::FieldCacheState> state) : state_(std::move(state))
{}

Result<FieldCache> FieldCache::open(const fs::path &dir, const FieldCacheOptions &options)
{
	if (const Validation v = options.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, dir.string() + ": " + v.message);
	try {
		if (auto ok = ensureFolder(dir); !ok)
			return std::unexpected(ok.error());
		if (::access(dir.c_str(), W_OK | X_OK) != 0)
			return makeError(ErrorCode::IoError,
			                 dir.string() +
			                         ": the field cache folder is not "
			                         "writable (" +
			                         errnoText(errno) + ")");
		FieldCache cache(std::make_shared<internal::FieldCacheState>(dir, options));
		// A failed sweep leaves old temporaries, which harms nothing.
		if (options.sweepOnOpen)
			(void)cache.sweepTemporaries();
		return cache;
	} catch (const std::exception &e) {
		return makeError(ErrorCode::IoError,
		                 dir.string() + ": cannot open the field cache (" + e.what() + ")");
	}
}

const fs::path &FieldCache::dir() const
{
	return state_->dir();
}

const FieldCacheOptions &FieldCache::options() const
{
	return state_->options();
}

fs::path FieldCache::entryPath(const FieldKey &key) const
{
	if (!isKey(key.hex))
		return {};
	return state_->dir() / key.hex.substr(0, 2) / (key.hex + ".exr");
}

fs::path FieldCache::leasePath(const FieldKey &key) const
{
	if (!isKey(key.hex))
		return {};
	return state_->dir() / key.hex.substr(0, 2) / (key.hex + ".lease");
}

bool FieldCache::contains(const FieldKey &key) const
{
	if (!isKey(key.hex))
		return false;
	struct stat st = {};
	return ::stat(entryPath(key).c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

EntryState FieldCache::state(const FieldKey &key) const
{
	if (!isKey(key.hex))
		return EntryState::Missing;
	if (contains(key))
		return EntryState::Done;
	auto lease = readLease(leasePath(key));
	if (lease && *lease && !isStale(**lease, state_->options().leaseTimeout))
		return EntryState::Running;
	return EntryState::Missing;
}

Result<FieldPair> FieldCache::load(const FieldKey &key) const
{
	if (!isKey(key.hex))
		return std::unexpected(invalidKey(key).error());
	const fs::path path = entryPath(key);
	try {
		auto entry = openEntry(path, key);
		if (!entry)
			return std::unexpected(entry.error());
		return decodeEntry(path, *entry);
	} catch (const std::exception &e) {
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": cannot read the field (" + e.what() + ")");
	}
}

Result<std::map<std::string, std::string>> FieldCache::attributes(const FieldKey &key) const
{
	if (!isKey(key.hex))
		return std::unexpected(invalidKey(key).error());
	const fs::path path = entryPath(key);
	try {
		auto entry = openEntry(path, key);
		if (!entry)
			return std::unexpected(entry.error());
		return std::move(entry->attributes);
	} catch (const std::exception &e) {
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": cannot read the field (" + e.what() + ")");
	}
}

Result<void> FieldCache::store(const FieldKey &key, const FieldPair &fields,
                               const std::map<std::string, std::string> &attributes)
{
	if (!isKey(key.hex))
		return invalidKey(key);
	if (auto ok = checkFields(fields); !ok)
		return ok;
	if (auto ok = checkAttributes(attributes); !ok)
		return ok;
	const fs::path path = entryPath(key);
	try {
		const std::vector<float> pixels = interleave(fields);
		auto bytes = encodeEntry(key, fields.flowAToB.cols, fields.flowAToB.rows, pixels,
		                         attributes);
		if (!bytes)
			return std::unexpected(bytes.error());
		return writeFileAtomic(path, *bytes);
	} catch (const std::exception &e) {
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write the field (" + e.what() + ")");
	}
}

Result<void> FieldCache::remove(const FieldKey &key)
{
	if (!isKey(key.hex))
		return invalidKey(key);
	const fs::path path = entryPath(key);
	if (::unlink(path.c_str()) != 0 && errno != ENOENT)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot remove (" + errnoText(errno) + ")");
	return {};
}

Result<std::optional<FieldLease>> FieldCache::tryLease(const FieldKey &key, std::string owner)
{
	if (!isKey(key.hex))
		return std::unexpected(invalidKey(key).error());
	const fs::path path = leasePath(key);
	try {
		if (auto ok = ensureFolder(path.parent_path()); !ok)
			return std::unexpected(ok.error());
		const auto timeout = state_->options().leaseTimeout;
		for (int attempt = 0; attempt < kLeaseAttempts; ++attempt) {
			auto created = createLease(path, owner);
			if (!created)
				return std::unexpected(created.error());
			if (*created) {
				try {
					state_->add(*created);
				} catch (...) {
					::unlink(path.c_str()); // no thread, no memory: no lease
					throw;
				}
				return std::optional<FieldLease>(FieldLease(state_, *created, key));
			}
			auto existing = readLease(path);
			if (!existing)
				return std::unexpected(existing.error());
			if (!*existing)
				continue; // released meanwhile: try again
			if (!isStale(**existing, timeout))
				return std::optional<FieldLease> {};
			auto broken = breakStale(path, **existing, timeout);
			if (!broken)
				return std::unexpected(broken.error());
			if (*broken == BreakResult::Busy)
				return std::optional<FieldLease> {};
		}
		// Others kept creating and breaking the lease: they are at work.
		return std::optional<FieldLease> {};
	} catch (const std::exception &e) {
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot take the lease (" + e.what() + ")");
	}
}

Result<std::size_t> FieldCache::sweepTemporaries()
{
	const fs::path &dir = state_->dir();
	const auto maxAge = state_->options().temporaryMaxAge;
	std::size_t removed = 0;
	std::error_code ec;
	fs::directory_iterator folders(dir, ec);
	if (ec)
		return makeError(ErrorCode::IoError, dir.string() +
		                                             ": cannot list the field cache (" +
		                                             ec.message() + ")");
	const auto now = nowSinceEpoch();
	for (; folders != fs::directory_iterator(); folders.increment(ec)) {
		if (ec)
			break;
		const std::string name = folders->path().filename().string();
		if (name.size() != 2 || !std::all_of(name.begin(), name.end(), [](char c) {
			    return std::isxdigit(static_cast<unsigned char>(c));
		    }))
			continue;
		std::error_code inner;
		fs::directory_iterator files(folders->path(), inner);
		for (; !inner && files != fs::directory_iterator(); files.increment(inner)) {
			const fs::path &file = files->path();
			// A writer killed between putting its entry in place and
			// releasing its lease leaves a lease beside a finished entry,
			// which no taker will ever break: gone once it is stale.
			if (file.extension() == ".lease") {
				fs::path entry = file;
				entry.replace_extension(".exr");
				struct stat st = {};
				auto lease = readLease(file);
				if (::stat(entry.c_str(), &st) == 0 && S_ISREG(st.st_mode) &&
				    lease && *lease &&
				    isStale(**lease, state_->options().leaseTimeout)) {
					auto broken = breakStale(file, **lease,
					                         state_->options().leaseTimeout);
					if (broken && *broken == BreakResult::Broken)
						++removed;
				}
				continue;
			}
			if (file.filename().string().find(".tmp") == std::string::npos)
				continue;
			struct stat st = {};
			if (::lstat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
				continue;
			const bool orphan = writerIsGone(file.filename().string()) ||
			                    now - sinceEpoch(st.st_mtim) > maxAge;
			if (orphan && ::unlink(file.c_str()) == 0)
				++removed;
		}
	}
	return removed;
}

} // namespace timeslice::core
