// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "take_journal.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

#include <xxhash.h>

namespace timeslice::core::internal {

namespace {

namespace fs = std::filesystem;

constexpr std::array<char, 8> kMagicV1 = { 'T', 'S', 'J', 'O', 'U', 'R', 'N', '1' };
constexpr std::array<char, 8> kMagicV2 = { 'T', 'S', 'J', 'O', 'U', 'R', 'N', '2' };
constexpr std::uint32_t kRecordMarker = 0x4a52'5354; // "TSRJ" little-endian

std::uint32_t fnv1a(const std::uint8_t *data, std::size_t size)
{
	std::uint32_t h = 2166136261u;
	for (std::size_t i = 0; i < size; ++i) {
		h ^= data[i];
		h *= 16777619u;
	}
	return h;
}

template <typename T> void put(std::uint8_t *dst, T value)
{
	std::memcpy(dst, &value, sizeof(T));
}
template <typename T> T get(const std::uint8_t *src)
{
	T value;
	std::memcpy(&value, src, sizeof(T));
	return value;
}

/// Sets an open file description lock of \p type on the whole of \p fd,
/// or tests for one (F_OFD_GETLK) when \p test.
bool ofdLock(int fd, short type, bool test, struct flock &lock)
{
	lock = {};
	lock.l_type = type;
	lock.l_whence = SEEK_SET;
	return ::fcntl(fd, test ? F_OFD_GETLK : F_OFD_SETLK, &lock) == 0;
}

std::string hostName()
{
	char name[256] = {};
	if (::gethostname(name, sizeof(name) - 1) != 0)
		return "this machine";
	return name;
}

} // namespace

bool validCameraId(const std::string &id)
{
	if (id.empty() || id == "." || id == ".." || id.size() > 64)
		return false;
	return std::all_of(id.begin(), id.end(), [](unsigned char c) {
		return std::isalnum(c) || c == '_' || c == '-' || c == '.';
	});
}

std::array<std::uint8_t, kJournalHeaderSize> journalHeader(int version, std::size_t frameSize)
{
	std::array<std::uint8_t, kJournalHeaderSize> header {};
	const auto &magic = version == 1 ? kMagicV1 : kMagicV2;
	std::memcpy(header.data(), magic.data(), magic.size());
	put<std::uint32_t>(header.data() + 8, static_cast<std::uint32_t>(recordSize(version)));
	put<std::uint32_t>(header.data() + 12, static_cast<std::uint32_t>(frameSize));
	return header;
}

std::size_t recordSize(int version)
{
	return version == 1 ? kRecordSizeV1 : kRecordSizeV2;
}

void encodeRecord(const JournalRecord &r, int version, std::uint8_t *b)
{
	std::memset(b, 0, recordSize(version));
	put<std::uint32_t>(b, static_cast<std::uint32_t>(r.kind));
	put<std::uint32_t>(b + 4, r.size);
	put<std::uint64_t>(b + 8, r.sequence);
	put<std::int64_t>(b + 16, r.deviceNs);
	put<std::int64_t>(b + 24, r.hostNs);
	put<std::uint64_t>(b + 32, r.offset);
	std::size_t end = 40;
	if (version != 1) {
		put<std::uint64_t>(b + 40, r.checksum);
		end = 48;
	}
	put<std::uint32_t>(b + end, fnv1a(b, end));
	put<std::uint32_t>(b + end + 4, kRecordMarker);
}

bool decodeRecord(const std::uint8_t *b, int version, JournalRecord &r)
{
	const std::size_t end = version == 1 ? 40 : 48;
	if (get<std::uint32_t>(b + end + 4) != kRecordMarker ||
	    get<std::uint32_t>(b + end) != fnv1a(b, end))
		return false;
	const auto kind = get<std::uint32_t>(b);
	if (kind < 1 || kind > 3)
		return false;
	r.kind = static_cast<JournalKind>(kind);
	r.size = get<std::uint32_t>(b + 4);
	r.sequence = get<std::uint64_t>(b + 8);
	r.deviceNs = get<std::int64_t>(b + 16);
	r.hostNs = get<std::int64_t>(b + 24);
	r.offset = get<std::uint64_t>(b + 32);
	r.checksum = version == 1 ? 0 : get<std::uint64_t>(b + 40);
	return true;
}

std::uint64_t dataChecksum(const std::uint8_t *data, std::size_t size)
{
	return XXH3_64bits(data, size);
}

Result<JournalScan> scanJournal(const fs::path &path, std::size_t frameSize)
{
	std::ifstream in(path, std::ios::binary);
	if (!in) {
		std::error_code ec;
		return makeError(fs::exists(path, ec) ? ErrorCode::IoError : ErrorCode::NotFound,
		                 path.string() + ": cannot open frame journal");
	}
	std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
	                                std::istreambuf_iterator<char>());
	JournalScan scan;
	scan.fileBytes = bytes.size();
	if (bytes.size() >= kJournalHeaderSize &&
	    std::memcmp(bytes.data(), kMagicV1.data(), kMagicV1.size()) == 0)
		scan.version = 1;
	else if (bytes.size() < kJournalHeaderSize ||
	         std::memcmp(bytes.data(), kMagicV2.data(), kMagicV2.size()) != 0)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": not a Timeslice frame journal (bad header)");
	const std::size_t size = recordSize(scan.version);
	const auto storedRecordSize = get<std::uint32_t>(bytes.data() + 8);
	const auto storedFrameSize = get<std::uint32_t>(bytes.data() + 12);
	if (storedRecordSize != size)
		return makeError(ErrorCode::InvalidData, path.string() + ": journal record size " +
		                                                 std::to_string(storedRecordSize) +
		                                                 ", expected " +
		                                                 std::to_string(size));
	if (storedFrameSize != frameSize)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": journal says frames of " +
		                         std::to_string(storedFrameSize) +
		                         " bytes, the manifest's format and size give " +
		                         std::to_string(frameSize));
	// Records are fixed-size, so a slot that does not check out (a torn
	// tail after a kill, or a page a power cut zeroed) costs only itself.
	std::size_t validEnd = kJournalHeaderSize;
	std::uint64_t bad = 0;
	for (std::size_t pos = kJournalHeaderSize; pos + size <= bytes.size(); pos += size) {
		JournalRecord r;
		if (!decodeRecord(bytes.data() + pos, scan.version, r)) {
			++bad;
			continue;
		}
		scan.records.push_back(r);
		scan.badSlots += bad;
		bad = 0;
		validEnd = pos + size;
	}
	scan.tornBytes = bytes.size() - validEnd;
	return scan;
}

std::string errnoText(int err)
{
	return std::system_category().message(err);
}

Result<void> syncFolder(const fs::path &dir)
{
	const fs::path folder = dir.empty() ? fs::path(".") : dir;
	const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (fd < 0)
		return makeError(ErrorCode::IoError, folder.string() + ": cannot open to sync (" +
		                                             errnoText(errno) + ")");
	const int rc = ::fsync(fd);
	const int err = errno;
	::close(fd);
	if (rc != 0)
		return makeError(ErrorCode::IoError,
		                 folder.string() + ": cannot sync (" + errnoText(err) + ")");
	return {};
}

fs::path lockPath(const fs::path &dir)
{
	return dir / "recorder.lock";
}

Result<int> lockTake(const fs::path &dir)
{
	const fs::path path = lockPath(dir);
	const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
	if (fd < 0)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot create (" + errnoText(errno) + ")");
	struct flock lock {
	};
	if (!ofdLock(fd, F_WRLCK, false, lock)) {
		const int err = errno;
		::close(fd);
		if (err == EAGAIN || err == EACCES) {
			const auto holder = takeLockHolder(dir);
			return makeError(ErrorCode::Busy,
			                 dir.string() + ": another recorder is writing this take" +
			                         (holder ? " (" + *holder + ")" : std::string {}));
		}
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot lock (" + errnoText(err) + ")");
	}
	const std::string who = "pid " + std::to_string(::getpid()) + " on " + hostName() + "\n";
	int err = 0;
	if (::ftruncate(fd, 0) != 0 ||
	    !writeAll(fd, reinterpret_cast<const std::uint8_t *>(who.data()), who.size(), err)) {
		err = err ? err : errno;
		::close(fd);
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write (" + errnoText(err) + ")");
	}
	return fd;
}

std::optional<std::string> takeLockHolder(const fs::path &dir)
{
	const fs::path path = lockPath(dir);
	const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
	if (fd < 0)
		return std::nullopt;
	struct flock lock {
	};
	const bool held = ofdLock(fd, F_WRLCK, true, lock) && lock.l_type != F_UNLCK;
	std::string who;
	if (held) {
		char text[256] = {};
		const ssize_t n = ::pread(fd, text, sizeof(text) - 1, 0);
		who.assign(text, n > 0 ? static_cast<std::size_t>(n) : 0);
		while (!who.empty() && (who.back() == '\n' || who.back() == '\r'))
			who.pop_back();
	}
	::close(fd);
	if (!held)
		return std::nullopt;
	return who.empty() ? std::string("a live recorder") : who;
}

} // namespace timeslice::core::internal
