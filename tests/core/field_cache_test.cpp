// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The field cache: content keys, bit-exact round trips and byte-identical
// files, corrupt and truncated entries refused with the file's name,
// stores that survive SIGKILL whole or not at all, and leases shared by
// racing processes (dead holders, old heartbeats, live holders, the
// heartbeat itself, concurrent takers of one stale lease).
#include "timeslice/core/field_cache.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <latch>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <xxhash.h>

#include "test_support.h"
#include "timeslice/core/field_io.h"

extern char **environ;

namespace fs = std::filesystem;
using namespace timeslice::core;
using namespace std::chrono_literals;

namespace {

// ------------------------------------------------------------ test data

/// The key of test pair \p i: tiny distinct images, a fixed signature.
FieldKey keyOf(int i)
{
	const cv::Mat a(4, 4, CV_8UC3, cv::Scalar(i & 255, (i >> 8) & 255, 1));
	const cv::Mat b(4, 4, CV_8UC3, cv::Scalar(i & 255, (i >> 8) & 255, 2));
	return fieldKey(a, b, "test solver", "");
}

/// A pair like the solver's: smooth flows with moving blocks, about a fifth
/// of the pixels invalid (NaN flow, mask 0).
FieldPair pairOf(int i, cv::Size size = { 64, 48 })
{
	const unsigned seed = static_cast<unsigned>(i) * 7919u + 17u;
	FieldPair p;
	p.flowAToB = timeslice::test::realisticField(size, seed, 3.0f);
	p.flowBToA = timeslice::test::realisticField(size, seed + 1, 3.0f);
	p.validA.create(size, CV_8UC1);
	p.validB.create(size, CV_8UC1);
	cv::RNG rng(seed);
	const float nan = std::numeric_limits<float>::quiet_NaN();
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x) {
			const bool a = rng.uniform(0, 5) != 0, b = rng.uniform(0, 5) != 0;
			p.validA.at<std::uint8_t>(y, x) = a ? 255 : 0;
			p.validB.at<std::uint8_t>(y, x) = b ? 255 : 0;
			if (!a)
				p.flowAToB.at<cv::Vec2f>(y, x) = cv::Vec2f(nan, nan);
			if (!b)
				p.flowBToA.at<cv::Vec2f>(y, x) = cv::Vec2f(nan, nan);
		}
	return p;
}

bool sameBits(const cv::Mat &a, const cv::Mat &b)
{
	if (a.type() != b.type() || a.size() != b.size())
		return false;
	for (int y = 0; y < a.rows; ++y)
		if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0)
			return false;
	return true;
}

::testing::AssertionResult samePair(const FieldPair &a, const FieldPair &b)
{
	if (!sameBits(a.flowAToB, b.flowAToB))
		return ::testing::AssertionFailure() << "flowAToB differs";
	if (!sameBits(a.flowBToA, b.flowBToA))
		return ::testing::AssertionFailure() << "flowBToA differs";
	if (!sameBits(a.validA, b.validA))
		return ::testing::AssertionFailure() << "validA differs";
	if (!sameBits(a.validB, b.validB))
		return ::testing::AssertionFailure() << "validB differs";
	return ::testing::AssertionSuccess();
}

std::vector<char> fileBytes(const fs::path &path)
{
	std::ifstream in(path, std::ios::binary);
	return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

void writeBytes(const fs::path &path, const std::vector<char> &bytes)
{
	std::ofstream out(path, std::ios::binary | std::ios::trunc);
	out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

void writeText(const fs::path &path, const std::string &text)
{
	std::ofstream out(path, std::ios::binary | std::ios::trunc);
	out << text;
}

std::string readText(const fs::path &path)
{
	std::ifstream in(path, std::ios::binary);
	std::ostringstream s;
	s << in.rdbuf();
	return s.str();
}

/// Sets \p path's mtime to \p age before now.
void ageFile(const fs::path &path, std::chrono::seconds age)
{
	struct timespec times[2] = {};
	::clock_gettime(CLOCK_REALTIME, &times[0]);
	times[0].tv_sec -= static_cast<time_t>(age.count());
	times[1] = times[0];
	ASSERT_EQ(::utimensat(AT_FDCWD, path.c_str(), times, 0), 0) << path;
}

/// Seconds since \p path's mtime.
double mtimeAge(const fs::path &path)
{
	struct stat st = {};
	if (::stat(path.c_str(), &st) != 0)
		return -1;
	struct timespec now = {};
	::clock_gettime(CLOCK_REALTIME, &now);
	return static_cast<double>(now.tv_sec - st.st_mtim.tv_sec) +
	       1e-9 * static_cast<double>(now.tv_nsec - st.st_mtim.tv_nsec);
}

/// Polls \p done every few milliseconds for up to \p limit (a bound for a
/// stuck test, not a timing assertion).
bool waitFor(const std::function<bool()> &done, std::chrono::milliseconds limit = 60s,
             std::chrono::microseconds poll = 2ms)
{
	const auto end = std::chrono::steady_clock::now() + limit;
	while (!done()) {
		if (std::chrono::steady_clock::now() > end)
			return false;
		std::this_thread::sleep_for(poll);
	}
	return true;
}

/// Whether process \p pid has a temporary file ("*.tmp-<host>-<pid>-*")
/// anywhere under \p dir.
bool hasTemporaryOf(const fs::path &dir, pid_t pid)
{
	// Appended piece by piece: GCC 12 reports a false -Wrestrict for "-" + string.
	std::string mark(1, '-');
	mark += std::to_string(pid);
	mark += '-';
	std::error_code ec;
	for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end;
	     it.increment(ec)) {
		const std::string name = it->path().filename().string();
		if (name.find(".tmp-") != std::string::npos && name.find(mark) != std::string::npos)
			return true;
	}
	return false;
}

/// The attributes in an EXR file's header (name -> raw value bytes), read
/// straight from the bytes (OpenImageIO would add attributes of its own
/// when reading): magic, version, then (name, type, size, value) until an
/// empty name. \p headerEnd receives the offset just past the header.
std::map<std::string, std::string> exrHeader(const std::vector<char> &bytes, std::size_t &headerEnd)
{
	std::map<std::string, std::string> attributes;
	std::size_t pos = 8;
	auto cString = [&] {
		std::string s;
		while (pos < bytes.size() && bytes[pos] != '\0')
			s += bytes[pos++];
		++pos;
		return s;
	};
	while (pos < bytes.size()) {
		const std::string name = cString();
		if (name.empty())
			break;
		cString(); // type
		std::int32_t size = 0;
		if (pos + sizeof(size) > bytes.size())
			break;
		std::memcpy(&size, bytes.data() + pos, sizeof(size));
		pos += sizeof(size);
		const std::size_t end =
		        std::min(bytes.size(), pos + static_cast<std::size_t>(size));
		attributes[name] = std::string(bytes.begin() + static_cast<std::ptrdiff_t>(pos),
		                               bytes.begin() + static_cast<std::ptrdiff_t>(end));
		pos = end;
	}
	headerEnd = pos;
	return attributes;
}

std::vector<fs::path> filesUnder(const fs::path &dir)
{
	std::vector<fs::path> files;
	for (const auto &e : fs::recursive_directory_iterator(dir))
		if (e.is_regular_file())
			files.push_back(e.path());
	std::sort(files.begin(), files.end());
	return files;
}

// ------------------------------------------------------- child processes
//
// A child is this test program run again (fork, then exec of
// /proc/self/exe) with TS_FIELD_CACHE_CHILD naming its role; the role runs
// before main() and the process exits from there. Exec rather than a bare
// fork: the parent has used OpenEXR, whose thread pool a forked child does
// not inherit, so a bare fork()ed child deadlocks at its first EXR write.

std::string childEnv(const char *name)
{
	const char *value = std::getenv((std::string("TS_FC_") + name).c_str());
	return value ? value : "";
}

/// Size of the pairs the "store" child writes.
const cv::Size kStoreSize(128, 96);

/// Stores test pairs (start + n) % 300 for n = 0, 1, ... without leases,
/// appending one byte to the progress file after each, until killed.
int childStore()
{
	auto cache = FieldCache::open(childEnv("DIR"));
	if (!cache)
		return 2;
	const int start = std::atoi(childEnv("START").c_str());
	const int progress = ::open(childEnv("PROGRESS").c_str(),
	                            O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
	for (int n = 0; n < 100000; ++n) {
		const int i = (start + n) % 300;
		if (!cache->store(keyOf(i), pairOf(i, kStoreSize),
		                  { { "index", std::to_string(i) } }))
			return 3;
		if (::write(progress, "+", 1) != 1)
			return 4;
	}
	return 0;
}

/// Solves test pairs 0..49 as a cooperating worker would: skip what is done
/// or leased, lease, check again, "solve" (10 ms), store, release; appends
/// each index it stored to OUT. Starts when GO exists.
int childRace()
{
	auto cache = FieldCache::open(childEnv("DIR"));
	if (!cache)
		return 2;
	writeText(childEnv("READY"), "ready");
	if (!waitFor([] { return fs::exists(childEnv("GO")); }))
		return 5;
	const int out =
	        ::open(childEnv("OUT").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
	for (int i = 0; i < 50; ++i) {
		const FieldKey key = keyOf(i);
		if (cache->contains(key))
			continue;
		auto lease = cache->tryLease(key, "race " + std::to_string(::getpid()));
		if (!lease)
			return 3;
		if (!*lease)
			continue;
		if (cache->contains(key)) // finished by the other while we leased
			continue;
		std::this_thread::sleep_for(10ms);
		if (!cache->store(key, pairOf(i)))
			return 4;
		const std::string line = std::to_string(i) + "\n";
		if (::write(out, line.data(), line.size()) != static_cast<ssize_t>(line.size()))
			return 6;
	}
	return 0;
}

/// Takes the lease of test key KEY, writes READY, then waits to be killed.
int childHold()
{
	auto cache = FieldCache::open(childEnv("DIR"));
	if (!cache)
		return 2;
	auto lease = cache->tryLease(keyOf(std::atoi(childEnv("KEY").c_str())), "holder");
	if (!lease || !*lease)
		return 3;
	writeText(childEnv("READY"), "ready");
	for (;;)
		::pause();
}

int runChild(const std::string &role)
{
	if (role == "store")
		return childStore();
	if (role == "race")
		return childRace();
	if (role == "hold")
		return childHold();
	return 100;
}

[[maybe_unused]] const int kChildRole = [] {
	if (const char *role = std::getenv("TS_FIELD_CACHE_CHILD"))
		::_exit(runChild(role));
	return 0;
}();

/// Starts this program as a child in \p role with TS_FC_<name>=<value> set.
pid_t spawnChild(const std::string &role, const std::map<std::string, std::string> &vars)
{
	std::vector<std::string> env;
	for (char **e = environ; *e; ++e)
		if (std::strncmp(*e, "TS_FC_", 6) != 0)
			env.emplace_back(*e);
	env.push_back("TS_FIELD_CACHE_CHILD=" + role);
	for (const auto &[name, value] : vars)
		env.push_back("TS_FC_" + name + "=" + value);
	std::vector<char *> envp;
	for (std::string &s : env)
		envp.push_back(s.data());
	envp.push_back(nullptr);
	char self[] = "/proc/self/exe";
	char *argv[] = { self, nullptr };
	// Everything the child needs is prepared: between fork and exec it may
	// only call async-signal-safe functions.
	const pid_t pid = ::fork();
	if (pid == 0) {
		::execve(self, argv, envp.data());
		::_exit(127);
	}
	return pid;
}

int waitExit(pid_t pid)
{
	int status = 0;
	if (::waitpid(pid, &status, 0) != pid)
		return -1;
	return WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
}

class FieldCacheTest : public timeslice::test::ScratchDirTest
{
protected:
	FieldCache openCache(const FieldCacheOptions &options = {})
	{
		auto cache = FieldCache::open(dir_ / "cache", options);
		EXPECT_TRUE(cache) << cache.error().message;
		return std::move(*cache);
	}
};

// ------------------------------------------------------------------ keys

TEST(FieldKeyTest, DependsOnOrderImagesAndSignatures)
{
	const cv::Mat a = timeslice::test::texturedImage({ 32, 24 }, 1);
	const cv::Mat b = timeslice::test::texturedImage({ 32, 24 }, 2);
	const FieldKey key = fieldKey(a, b, "solver", "constraints");
	ASSERT_TRUE(parseFieldKey(key.hex)) << key.hex;
	EXPECT_EQ(key, fieldKey(a.clone(), b.clone(), "solver", "constraints"));
	EXPECT_EQ(key, fieldKey(imageDigest(a), imageDigest(b), "solver", "constraints"));

	EXPECT_NE(key, fieldKey(b, a, "solver", "constraints"));
	EXPECT_NE(key, fieldKey(a, b, "solver2", "constraints"));
	EXPECT_NE(key, fieldKey(a, b, "solver", "constraints2"));
	EXPECT_NE(key, fieldKey(a, b, "solver", ""));
	// Each signature is length-prefixed: moving text from one to the other
	// changes the key.
	EXPECT_NE(fieldKey(a, b, "ab", "c"), fieldKey(a, b, "a", "bc"));
	cv::Mat changed = a.clone();
	changed.at<cv::Vec3b>(23, 31)[2] ^= 1;
	EXPECT_NE(key, fieldKey(changed, b, "solver", "constraints"));
}

TEST(FieldKeyTest, DigestCoversShapeAndTypeNotPadding)
{
	const cv::Mat image = timeslice::test::texturedImage({ 32, 24 }, 3);
	const ImageDigest digest = imageDigest(image);
	// The same bytes as another shape or type are another image.
	EXPECT_NE(digest, imageDigest(image.reshape(3, 12)));
	EXPECT_NE(digest, imageDigest(image.reshape(1, 24)));
	// A view with padding between its rows hashes like its copy.
	const cv::Mat big = timeslice::test::texturedImage({ 64, 48 }, 4);
	const cv::Mat view = big(cv::Rect(5, 7, 32, 24));
	ASSERT_FALSE(view.isContinuous());
	EXPECT_EQ(imageDigest(view), imageDigest(view.clone()));
	EXPECT_NE(imageDigest(view), imageDigest(big));
}

/// Appends \p value as 8 little-endian bytes.
void appendU64(std::vector<std::uint8_t> &bytes, std::uint64_t value)
{
	for (int i = 0; i < 8; ++i)
		bytes.push_back(static_cast<std::uint8_t>(value >> (8 * i)));
}

void appendString(std::vector<std::uint8_t> &bytes, std::string_view text)
{
	appendU64(bytes, text.size());
	bytes.insert(bytes.end(), text.begin(), text.end());
}

std::array<std::uint8_t, 16> oneShot128(const std::vector<std::uint8_t> &bytes)
{
	XXH128_canonical_t canonical;
	XXH128_canonicalFromHash(&canonical, XXH3_128bits(bytes.data(), bytes.size()));
	std::array<std::uint8_t, 16> out {};
	std::memcpy(out.data(), canonical.digest, out.size());
	return out;
}

// The derivation is frozen: existing caches are found again only if it
// stays the same, so a deliberate change must change the format tags. The
// key is checked against the documented layout hashed in one go, and
// against its value when the cache was written.
TEST(FieldKeyTest, DerivationIsTheDocumentedOne)
{
	cv::Mat a(2, 3, CV_8UC3), b(2, 3, CV_8UC3);
	for (int i = 0; i < 18; ++i) {
		a.data[i] = static_cast<std::uint8_t>(i);
		b.data[i] = static_cast<std::uint8_t>(100 + i);
	}
	auto digestOf = [](const cv::Mat &m) {
		std::vector<std::uint8_t> bytes;
		appendString(bytes, "timeslice.field-cache.image.v1");
		for (std::uint64_t v : { 2, 2, 3, CV_8UC3 })
			appendU64(bytes, v);
		bytes.insert(bytes.end(), m.data, m.data + 18);
		return oneShot128(bytes);
	};
	EXPECT_EQ(imageDigest(a).bytes, digestOf(a));
	std::vector<std::uint8_t> bytes;
	appendString(bytes, "timeslice.field-cache.key.v1");
	for (const auto &d : { digestOf(a), digestOf(b) })
		bytes.insert(bytes.end(), d.begin(), d.end());
	appendString(bytes, "preset = hybrid\n");
	appendString(bytes, "");
	const auto expected = oneShot128(bytes);
	std::string hex;
	for (std::uint8_t byte : expected) {
		static constexpr char kDigits[] = "0123456789abcdef";
		hex += kDigits[byte >> 4];
		hex += kDigits[byte & 15];
	}
	const FieldKey key = fieldKey(a, b, "preset = hybrid\n", "");
	EXPECT_EQ(key.hex, hex);
	EXPECT_EQ(key.hex, "5cff695311c43fb657ec355809cf273b");
}

TEST(FieldKeyTest, ParseRejectsWhatIsNotAKey)
{
	EXPECT_TRUE(parseFieldKey("0123456789abcdef0123456789abcdef"));
	for (const char *bad :
	     { "", "0123456789ABCDEF0123456789ABCDEF", "0123456789abcdef0123456789abcde",
	       "../../../../etc/passwd", "0123456789abcdef0123456789abcdeg" }) {
		auto parsed = parseFieldKey(bad);
		ASSERT_FALSE(parsed) << bad;
		EXPECT_EQ(parsed.error().code, ErrorCode::InvalidArgument);
	}
}

// ------------------------------------------------------------ round trip

TEST_F(FieldCacheTest, RoundTripIsBitExact)
{
	FieldCache cache = openCache();
	FieldPair pair = pairOf(1);
	// Values a careless conversion would change: NaNs with a payload, a
	// sign or signalling, -0, infinities, a denormal.
	const std::uint32_t specials[] = { 0x7fc12345u, 0xffc00000u, 0x7f800001u, 0x80000000u,
		                           0x7f800000u, 0xff800000u, 0x00000001u, 0x3f800000u };
	for (int i = 0; i < 8; ++i) {
		pair.flowAToB.at<float>(0, i) = std::bit_cast<float>(specials[i]);
		pair.flowBToA.at<float>(1, 7 - i) = std::bit_cast<float>(specials[i]);
	}
	pair.validA.at<std::uint8_t>(2, 2) = 7; // any byte, not only 0 and 255
	const FieldKey key = keyOf(1);
	EXPECT_FALSE(cache.contains(key));
	EXPECT_EQ(cache.state(key), EntryState::Missing);
	auto missing = cache.load(key);
	ASSERT_FALSE(missing);
	EXPECT_EQ(missing.error().code, ErrorCode::NotFound);

	const std::map<std::string, std::string> attributes = {
		{ "take", "take7" },
		{ "cameras", "c3 c4" },
		{ "frames", "120 120" },
		{ "preset", "hybrid" },
		{ "note", "with = signs, spaces and ünïcödé" }
	};
	auto stored = cache.store(key, pair, attributes);
	ASSERT_TRUE(stored) << stored.error().message;
	EXPECT_TRUE(cache.contains(key));
	EXPECT_EQ(cache.state(key), EntryState::Done);
	EXPECT_TRUE(fs::exists(dir_ / "cache" / key.hex.substr(0, 2) / (key.hex + ".exr")));
	EXPECT_EQ(cache.entryPath(key), dir_ / "cache" / key.hex.substr(0, 2) / (key.hex + ".exr"));

	auto loaded = cache.load(key);
	ASSERT_TRUE(loaded) << loaded.error().message;
	EXPECT_TRUE(samePair(*loaded, pair));
	auto back = cache.attributes(key);
	ASSERT_TRUE(back) << back.error().message;
	EXPECT_EQ(*back, attributes);
	// Only the entry itself is left in the folder: no temporary, no lease.
	EXPECT_EQ(filesUnder(dir_ / "cache"), std::vector<fs::path> { cache.entryPath(key) });
}

TEST_F(FieldCacheTest, NonContinuousInputsAreStoredAsTheirContent)
{
	FieldCache cache = openCache();
	const FieldPair big = pairOf(2, { 80, 60 });
	const cv::Rect roi(3, 5, 64, 48);
	const FieldPair view { big.flowAToB(roi), big.flowBToA(roi), big.validA(roi),
		               big.validB(roi) };
	ASSERT_TRUE(cache.store(keyOf(2), view));
	auto loaded = cache.load(keyOf(2));
	ASSERT_TRUE(loaded) << loaded.error().message;
	EXPECT_TRUE(samePair(*loaded, FieldPair { view.flowAToB.clone(), view.flowBToA.clone(),
	                                          view.validA.clone(), view.validB.clone() }));
}

TEST_F(FieldCacheTest, SameSolveGivesByteIdenticalFiles)
{
	auto one = FieldCache::open(dir_ / "one");
	auto two = FieldCache::open(dir_ / "two");
	ASSERT_TRUE(one && two);
	const FieldPair pair = pairOf(3, { 96, 72 });
	const std::map<std::string, std::string> attributes = { { "take", "t" } };
	ASSERT_TRUE(one->store(keyOf(3), pair, attributes));
	ASSERT_TRUE(two->store(keyOf(3), pair, attributes));
	const std::vector<char> first = fileBytes(one->entryPath(keyOf(3)));
	EXPECT_EQ(first, fileBytes(two->entryPath(keyOf(3))));
	// Stored again into the same cache (replacing the entry): the same bytes.
	ASSERT_TRUE(one->store(keyOf(3), pair, attributes));
	EXPECT_EQ(first, fileBytes(one->entryPath(keyOf(3))));
	// Whatever OpenEXR's thread count (machines differ in cores).
	int threads = 0;
	OIIO::getattribute("exr_threads", threads);
	for (int t : { -1, 1, 5 }) {
		OIIO::attribute("exr_threads", t);
		ASSERT_TRUE(two->store(keyOf(3), pair, attributes));
		EXPECT_EQ(first, fileBytes(two->entryPath(keyOf(3)))) << "exr_threads " << t;
	}
	OIIO::attribute("exr_threads", threads);

	// Nothing run-dependent in the header: OpenEXR's required attributes,
	// the cache's own, and OpenImageIO's capture date left empty (without
	// one it would write the time of writing); no Software, no host.
	std::size_t headerEnd = 0;
	const auto header = exrHeader(first, headerEnd);
	std::vector<std::string> names;
	for (const auto &[name, value] : header)
		names.push_back(name);
	EXPECT_EQ(names, (std::vector<std::string> {
	                         "capDate", "channels", "compression", "dataWindow",
	                         "displayWindow", "lineOrder", "pixelAspectRatio",
	                         "screenWindowCenter", "screenWindowWidth", "timeslice:attr:take",
	                         "timeslice:checksum", "timeslice:format", "timeslice:key" }));
	EXPECT_EQ(header.at("capDate"), "");
	EXPECT_EQ(header.at("timeslice:key"), keyOf(3).hex);

	// Other content, other bytes (the comparison can fail).
	FieldPair other = pair;
	other.flowAToB = pair.flowAToB.clone();
	other.flowAToB.at<float>(10, 10) += 0.5f;
	ASSERT_TRUE(two->store(keyOf(3), other, attributes));
	EXPECT_NE(first, fileBytes(two->entryPath(keyOf(3))));
}

TEST_F(FieldCacheTest, EntryIsOneLosslessSixChannelExr)
{
	FieldCache cache = openCache();
	const FieldPair pair = pairOf(4);
	ASSERT_TRUE(cache.store(keyOf(4), pair));
	auto in = OIIO::ImageInput::open(cache.entryPath(keyOf(4)).string());
	ASSERT_TRUE(in) << OIIO::geterror();
	const OIIO::ImageSpec &spec = in->spec();
	EXPECT_EQ(spec.width, 64);
	EXPECT_EQ(spec.height, 48);
	EXPECT_EQ(spec.format, OIIO::TypeDesc::FLOAT);
	EXPECT_EQ(spec.get_string_attribute("compression"), "zip");
	EXPECT_EQ(spec.get_string_attribute("timeslice:key"), keyOf(4).hex);
	std::set<std::string> names;
	for (int c = 0; c < spec.nchannels; ++c)
		names.insert(spec.channel_name(c));
	EXPECT_EQ(names,
	          (std::set<std::string> { "ab.u", "ab.v", "a.valid", "ba.u", "ba.v", "b.valid" }));
	// Read by another program, the channels are the pair's.
	const int abU = spec.channelindex("ab.u"), bValid = spec.channelindex("b.valid");
	std::vector<float> pixels(static_cast<std::size_t>(spec.image_pixels()) * 6);
	ASSERT_TRUE(in->read_image(0, 0, 0, 6, OIIO::TypeDesc::FLOAT, pixels.data()));
	const std::size_t p = 20 * 64 + 30;
	const float u = pixels[p * 6 + static_cast<std::size_t>(abU)];
	const float expected = pair.flowAToB.at<cv::Vec2f>(20, 30)[0];
	EXPECT_TRUE(std::isnan(expected) ? std::isnan(u) : u == expected);
	EXPECT_EQ(pixels[p * 6 + static_cast<std::size_t>(bValid)],
	          static_cast<float>(pair.validB.at<std::uint8_t>(20, 30)));
}

TEST_F(FieldCacheTest, BadInputsAreRefused)
{
	FieldCache cache = openCache();
	const FieldPair good = pairOf(5);
	auto expectInvalid = [&](const Result<void> &r, const char *what) {
		ASSERT_FALSE(r) << what;
		EXPECT_EQ(r.error().code, ErrorCode::InvalidArgument) << what;
	};
	expectInvalid(cache.store(FieldKey { "../evil" }, good), "bad key");
	FieldPair wrongType = good;
	good.flowAToB.convertTo(wrongType.flowAToB, CV_64FC2);
	expectInvalid(cache.store(keyOf(5), wrongType), "CV_64FC2 flow");
	FieldPair wrongSize = good;
	wrongSize.validB = cv::Mat(47, 64, CV_8UC1, cv::Scalar(255));
	expectInvalid(cache.store(keyOf(5), wrongSize), "mask of another size");
	expectInvalid(cache.store(keyOf(5), FieldPair {}), "empty pair");
	expectInvalid(cache.store(keyOf(5), good, { { "", "x" } }), "empty attribute name");
	expectInvalid(cache.store(keyOf(5), good, { { "a", std::string("x\0y", 3) } }),
	              "NUL in a value");
	EXPECT_FALSE(cache.contains(keyOf(5)));
	EXPECT_FALSE(cache.contains(FieldKey { "../evil" }));
	EXPECT_TRUE(cache.entryPath(FieldKey { "../evil" }).empty());
	auto lease = cache.tryLease(FieldKey { "x" }, "o");
	ASSERT_FALSE(lease);
	EXPECT_EQ(lease.error().code, ErrorCode::InvalidArgument);

	FieldCacheOptions options;
	options.heartbeatInterval = 40s; // more than half of the 60 s timeout
	auto refused = FieldCache::open(dir_ / "other", options);
	ASSERT_FALSE(refused);
	EXPECT_EQ(refused.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(refused.error().message.find("heartbeatInterval"), std::string::npos);
}

// ------------------------------------------------------------ corruption

::testing::AssertionResult isInvalidDataNaming(const Result<FieldPair> &r, const fs::path &path)
{
	if (r)
		return ::testing::AssertionFailure() << "loaded";
	if (r.error().code != ErrorCode::InvalidData)
		return ::testing::AssertionFailure()
		       << "code " << static_cast<int>(r.error().code) << ": " << r.error().message;
	if (r.error().message.find(path.string()) == std::string::npos)
		return ::testing::AssertionFailure()
		       << "message without the file: " << r.error().message;
	return ::testing::AssertionSuccess() << r.error().message;
}

TEST_F(FieldCacheTest, FlippedByteInThePixelDataIsInvalidData)
{
	FieldCache cache = openCache();
	const FieldKey key = keyOf(6);
	ASSERT_TRUE(cache.store(key, pairOf(6, { 160, 120 })));
	const fs::path path = cache.entryPath(key);
	const std::vector<char> good = fileBytes(path);
	std::size_t headerEnd = 0;
	exrHeader(good, headerEnd);
	// After the header: the offset table (one 64-bit offset per 16-line ZIP
	// chunk), then the chunks.
	const std::size_t dataBegin = headerEnd + 8 * ((120 + 15) / 16);
	ASSERT_LT(dataBegin + 100, good.size());
	const std::size_t span = good.size() - dataBegin;
	for (std::size_t at : { dataBegin + 8, dataBegin + span / 4, dataBegin + span / 2,
	                        dataBegin + 3 * span / 4, good.size() - 1 }) {
		std::vector<char> bad = good;
		bad[at] = static_cast<char>(bad[at] ^ 0x20);
		writeBytes(path, bad);
		EXPECT_TRUE(isInvalidDataNaming(cache.load(key), path)) << "byte " << at;
	}
	ASSERT_TRUE(cache.remove(key));
	EXPECT_FALSE(cache.contains(key));
	EXPECT_EQ(cache.load(key).error().code, ErrorCode::NotFound);
	EXPECT_TRUE(cache.remove(key)); // already gone: still fine
	ASSERT_TRUE(cache.store(key, pairOf(6, { 160, 120 })));
	EXPECT_TRUE(cache.load(key));
}

TEST_F(FieldCacheTest, TruncatedFileIsInvalidData)
{
	FieldCache cache = openCache();
	const FieldKey key = keyOf(7);
	ASSERT_TRUE(cache.store(key, pairOf(7, { 160, 120 })));
	const fs::path path = cache.entryPath(key);
	const std::vector<char> good = fileBytes(path);
	std::size_t headerEnd = 0;
	exrHeader(good, headerEnd);
	for (std::size_t size : { good.size() - 1, good.size() / 2, headerEnd + 20, headerEnd / 2,
	                          std::size_t { 4 }, std::size_t { 0 } }) {
		writeBytes(path, std::vector<char>(good.begin(), good.begin() + size));
		EXPECT_TRUE(isInvalidDataNaming(cache.load(key), path)) << size << " bytes";
	}
	ASSERT_TRUE(cache.remove(key));
	EXPECT_FALSE(fs::exists(path));
}

TEST_F(FieldCacheTest, ValidExrWithStaleChecksumIsInvalidData)
{
	FieldCache cache = openCache();
	const FieldKey key = keyOf(8);
	ASSERT_TRUE(cache.store(key, pairOf(8), { { "note", "aaaa" } }));
	const fs::path path = cache.entryPath(key);
	const std::vector<char> good = fileBytes(path);

	// Pixels changed and written back as a perfectly good EXR with the
	// original header: only the checksum can tell.
	{
		auto in = OIIO::ImageInput::open(path.string());
		ASSERT_TRUE(in);
		OIIO::ImageSpec spec = in->spec();
		std::vector<float> pixels(static_cast<std::size_t>(spec.image_pixels()) * 6);
		ASSERT_TRUE(in->read_image(0, 0, 0, 6, OIIO::TypeDesc::FLOAT, pixels.data()));
		in->close();
		pixels[100] = 1234.5f;
		spec.attribute("DateTime", "");
		auto out = OIIO::ImageOutput::create(path.string());
		ASSERT_TRUE(out && out->open(path.string(), spec));
		ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()));
		ASSERT_TRUE(out->close());
	}
	auto changed = cache.load(key);
	ASSERT_TRUE(isInvalidDataNaming(changed, path));
	EXPECT_NE(changed.error().message.find("checksum"), std::string::npos);

	// A caller attribute edited in place (same length, header intact): the
	// checksum covers the attributes too.
	std::vector<char> edited = good;
	const std::string needle = "aaaa";
	auto it = std::search(edited.begin(), edited.end(), needle.begin(), needle.end());
	ASSERT_NE(it, edited.end());
	std::copy_n("bbbb", 4, it);
	writeBytes(path, edited);
	auto tampered = cache.load(key);
	ASSERT_TRUE(isInvalidDataNaming(tampered, path));
	EXPECT_NE(tampered.error().message.find("checksum"), std::string::npos);
}

TEST_F(FieldCacheTest, WrongKeyWrongChannelsAndNonExrAreInvalidData)
{
	FieldCache cache = openCache();
	ASSERT_TRUE(cache.store(keyOf(9), pairOf(9)));
	// Another key's entry under this key's name.
	const fs::path path = cache.entryPath(keyOf(10));
	fs::create_directories(path.parent_path());
	fs::copy_file(cache.entryPath(keyOf(9)), path);
	auto wrongKey = cache.load(keyOf(10));
	ASSERT_TRUE(isInvalidDataNaming(wrongKey, path));
	EXPECT_NE(wrongKey.error().message.find(keyOf(9).hex), std::string::npos);
	EXPECT_FALSE(cache.attributes(keyOf(10)));

	// A plain two-channel field file.
	fs::remove(path);
	ASSERT_TRUE(writeField(path, timeslice::test::constantField({ 64, 48 }, 1.0f, 2.0f)));
	auto wrongChannels = cache.load(keyOf(10));
	ASSERT_TRUE(isInvalidDataNaming(wrongChannels, path));
	EXPECT_NE(wrongChannels.error().message.find("channels"), std::string::npos);

	writeText(path, "not an image at all");
	EXPECT_TRUE(isInvalidDataNaming(cache.load(keyOf(10)), path));
	ASSERT_TRUE(cache.remove(keyOf(10)));
	EXPECT_TRUE(cache.load(keyOf(9)));
}

// ------------------------------------------------------------- atomicity

TEST_F(FieldCacheTest, WriterKilledMidStoreLeavesOnlyWholeEntries)
{
	const fs::path dir = dir_ / "cache";
	const fs::path progress = dir_ / "progress";
	std::size_t temporaries = 0, killedWhileWriting = 0;
	// Three writers in turn, each killed after a different number of
	// stores, as soon as it is seen with a temporary file open (so the kill
	// lands mid-write); later writers also replace entries of earlier ones.
	for (int round = 0; round < 3; ++round) {
		fs::remove(progress);
		const pid_t child = spawnChild("store", { { "DIR", dir.string() },
		                                          { "START", std::to_string(round * 6) },
		                                          { "PROGRESS", progress.string() } });
		ASSERT_GT(child, 0);
		const std::uintmax_t target = 8 + 4 * static_cast<std::uintmax_t>(round);
		const bool stored = waitFor([&] {
			std::error_code ec;
			return fs::file_size(progress, ec) >= target && !ec;
		});
		const bool writing =
		        stored && waitFor([&] { return hasTemporaryOf(dir, child); }, 5s, 100us);
		::kill(child, SIGKILL);
		ASSERT_EQ(waitExit(child), 1000 + SIGKILL) << "the writer did not run until killed";
		ASSERT_TRUE(stored);
		killedWhileWriting += writing ? 1 : 0;
	}

	std::map<std::string, int> indexOf;
	for (int i = 0; i < 300; ++i)
		indexOf[keyOf(i).hex] = i;
	// Opened without the sweep, to see what the kills left.
	FieldCacheOptions noSweep;
	noSweep.sweepOnOpen = false;
	auto cache = FieldCache::open(dir, noSweep);
	ASSERT_TRUE(cache);
	std::size_t entries = 0;
	for (const fs::path &file : filesUnder(dir)) {
		const std::string name = file.filename().string();
		if (name.find(".tmp") != std::string::npos) {
			++temporaries;
			continue;
		}
		ASSERT_EQ(file.extension(), ".exr") << file;
		const auto it = indexOf.find(file.stem().string());
		ASSERT_NE(it, indexOf.end()) << file;
		auto loaded = cache->load(FieldKey { it->first });
		ASSERT_TRUE(loaded) << loaded.error().message;
		EXPECT_TRUE(samePair(*loaded, pairOf(it->second, kStoreSize))) << file;
		auto attributes = cache->attributes(FieldKey { it->first });
		ASSERT_TRUE(attributes);
		EXPECT_EQ(attributes->at("index"), std::to_string(it->second));
		++entries;
	}
	// Rounds stored at least [0, 8), [6, 18) and [12, 28).
	EXPECT_GE(entries, 28u);
	// At least one kill landed mid-write (else the test proved nothing):
	// its temporary is left, and no entry was torn.
	EXPECT_GE(temporaries, 1u);
	std::printf(
	        "[          ] %zu whole entries; %zu of 3 writers killed just after a temporary "
	        "file was seen, %zu temporaries left\n",
	        entries, killedWhileWriting, temporaries);

	// The writers were processes of this machine and are gone: their
	// temporaries are swept at once, however fresh.
	auto removed = cache->sweepTemporaries();
	ASSERT_TRUE(removed) << removed.error().message;
	EXPECT_EQ(*removed, temporaries);
	for (const fs::path &file : filesUnder(dir))
		EXPECT_EQ(file.extension(), ".exr") << file;
}

TEST_F(FieldCacheTest, SweepRemovesOnlyOldTemporaries)
{
	FieldCache cache = openCache();
	const FieldKey key = keyOf(11);
	ASSERT_TRUE(cache.store(key, pairOf(11)));
	const fs::path folder = cache.entryPath(key).parent_path();
	const fs::path oldTemp = folder / (key.hex + ".exr.tmp-host-1-2");
	const fs::path freshTemp = folder / (key.hex + ".exr.tmp-host-1-3");
	const fs::path oldBreaker = folder / (key.hex + ".lease.tmp-break");
	for (const fs::path &p : { oldTemp, freshTemp, oldBreaker })
		writeText(p, "partial");
	ageFile(oldTemp, 2h);
	ageFile(oldBreaker, 2h);
	ageFile(cache.entryPath(key), 2h);
	auto removed = cache.sweepTemporaries();
	ASSERT_TRUE(removed) << removed.error().message;
	EXPECT_EQ(*removed, 2u);
	EXPECT_FALSE(fs::exists(oldTemp));
	EXPECT_FALSE(fs::exists(oldBreaker));
	EXPECT_TRUE(fs::exists(freshTemp));
	EXPECT_TRUE(cache.load(key));

	// open() sweeps too.
	ageFile(freshTemp, 2h);
	ASSERT_TRUE(FieldCache::open(dir_ / "cache"));
	EXPECT_FALSE(fs::exists(freshTemp));
}

TEST_F(FieldCacheTest, SweepRemovesAtOnceWhatAGoneProcessOfThisMachineLeft)
{
	FieldCache cache = openCache();
	const FieldKey key = keyOf(12);
	ASSERT_TRUE(cache.store(key, pairOf(12)));
	const fs::path folder = cache.entryPath(key).parent_path();

	const pid_t child = ::fork();
	ASSERT_GE(child, 0);
	if (child == 0)
		_exit(0);
	int status = 0;
	ASSERT_EQ(::waitpid(child, &status, 0), child);

	// Fresh files all: the dead child's goes, the live writers' stay, and
	// so does one from another machine (its pid means nothing here).
	const fs::path dead = folder / (key.hex + ".exr" + internal::temporarySuffixOf(child, 0));
	const fs::path mine =
	        folder / (key.hex + ".exr" + internal::temporarySuffixOf(::getpid(), 1));
	const fs::path parent =
	        folder / (key.hex + ".exr" + internal::temporarySuffixOf(::getppid(), 2));
	const fs::path foreign =
	        folder / (key.hex + ".exr.tmp-elsewhere-0badc0de-" + std::to_string(child) + "-3");
	for (const fs::path &p : { dead, mine, parent, foreign })
		writeText(p, "partial");
	auto removed = cache.sweepTemporaries();
	ASSERT_TRUE(removed) << removed.error().message;
	EXPECT_EQ(*removed, 1u);
	EXPECT_FALSE(fs::exists(dead));
	EXPECT_TRUE(fs::exists(mine));
	EXPECT_TRUE(fs::exists(parent));
	EXPECT_TRUE(fs::exists(foreign));
	EXPECT_TRUE(cache.load(key));
}

TEST_F(FieldCacheTest, SweepRemovesTheLeaseAGoneWriterLeftBesideItsFinishedEntry)
{
	FieldCache cache = openCache();
	const FieldKey done = keyOf(13), open = keyOf(14);
	auto a = cache.tryLease(done, "killed");
	auto b = cache.tryLease(open, "killed");
	ASSERT_TRUE(a && *a && b && *b);
	ASSERT_TRUE(cache.store(done, pairOf(13)));
	// Both leases as a writer killed right then would have left them: its
	// pid (a child that has ended) in place of ours, in files of their own.
	const pid_t child = ::fork();
	ASSERT_GE(child, 0);
	if (child == 0)
		_exit(0);
	int status = 0;
	ASSERT_EQ(::waitpid(child, &status, 0), child);
	const std::string pid = "\"pid\":" + std::to_string(::getpid());
	for (const FieldKey &key : { done, open }) {
		std::string text = readText(cache.leasePath(key));
		const auto at = text.find(pid);
		ASSERT_NE(at, std::string::npos) << text;
		text.replace(at, pid.size(), "\"pid\":" + std::to_string(child));
		const fs::path moved = cache.leasePath(key).string() + ".rewritten";
		writeText(moved, text);
		fs::rename(moved, cache.leasePath(key));
	}
	a->reset(); // the leases are not theirs any more: left in place
	b->reset();
	ASSERT_TRUE(fs::exists(cache.leasePath(done)));
	ASSERT_TRUE(fs::exists(cache.leasePath(open)));
	auto removed = cache.sweepTemporaries();
	ASSERT_TRUE(removed) << removed.error().message;
	EXPECT_EQ(*removed, 1u);
	EXPECT_FALSE(fs::exists(cache.leasePath(done)));
	EXPECT_TRUE(cache.load(done));
	// The other stays for a taker to break (its pair is still to solve).
	EXPECT_TRUE(fs::exists(cache.leasePath(open)));
	EXPECT_EQ(cache.state(open), EntryState::Missing);
}

// ---------------------------------------------------------------- leases

/// A lease file as another machine's process would have written it.
void writeForeignLease(const fs::path &path, const std::string &owner)
{
	fs::create_directories(path.parent_path());
	writeText(path, "{\"host\":\"another-host.invalid\",\"pid\":4242,\"owner\":\"" + owner +
	                        "\",\"started\":\"2026-01-01T00:00:00Z\"}\n");
}

TEST_F(FieldCacheTest, RacingProcessesSolveDisjointSubsetsCoveringAllKeys)
{
	const fs::path dir = dir_ / "cache";
	std::vector<pid_t> children;
	for (int c = 0; c < 2; ++c) {
		children.push_back(spawnChild(
		        "race", { { "DIR", dir.string() },
		                  { "READY", (dir_ / ("ready" + std::to_string(c))).string() },
		                  { "GO", (dir_ / "go").string() },
		                  { "OUT", (dir_ / ("out" + std::to_string(c))).string() } }));
		ASSERT_GT(children.back(), 0);
	}
	ASSERT_TRUE(waitFor(
	        [&] { return fs::exists(dir_ / "ready0") && fs::exists(dir_ / "ready1"); }));
	writeText(dir_ / "go", "go");
	for (pid_t child : children)
		ASSERT_EQ(waitExit(child), 0);

	std::map<int, int> storedBy;
	std::vector<std::size_t> counts;
	for (int c = 0; c < 2; ++c) {
		std::istringstream lines(readText(dir_ / ("out" + std::to_string(c))));
		std::size_t n = 0;
		for (int i; lines >> i; ++n) {
			EXPECT_TRUE(storedBy.emplace(i, c).second)
			        << "key " << i << " stored twice";
			EXPECT_GE(i, 0);
			EXPECT_LT(i, 50);
		}
		counts.push_back(n);
	}
	EXPECT_EQ(storedBy.size(), 50u) << "some keys were stored by neither";
	std::printf("[          ] the two workers stored %zu and %zu keys\n", counts[0], counts[1]);

	auto cache = FieldCache::open(dir);
	ASSERT_TRUE(cache);
	for (int i = 0; i < 50; ++i) {
		EXPECT_EQ(cache->state(keyOf(i)), EntryState::Done) << i;
		auto loaded = cache->load(keyOf(i));
		ASSERT_TRUE(loaded) << loaded.error().message;
		EXPECT_TRUE(samePair(*loaded, pairOf(i)));
	}
	// Every lease was released.
	for (const fs::path &file : filesUnder(dir))
		EXPECT_EQ(file.extension(), ".exr") << file;
}

TEST_F(FieldCacheTest, LeaseOfAKilledProcessIsTakenOverAtOnce)
{
	FieldCache cache = openCache(); // default 60 s timeout: only the pid tells
	const FieldKey key = keyOf(12);
	const pid_t child = spawnChild("hold", { { "DIR", (dir_ / "cache").string() },
	                                         { "KEY", "12" },
	                                         { "READY", (dir_ / "ready").string() } });
	ASSERT_GT(child, 0);
	ASSERT_TRUE(waitFor([&] { return fs::exists(dir_ / "ready"); }));
	EXPECT_EQ(cache.state(key), EntryState::Running);
	auto whileAlive = cache.tryLease(key, "parent");
	ASSERT_TRUE(whileAlive) << whileAlive.error().message;
	EXPECT_FALSE(*whileAlive) << "took the lease of a live process";
	EXPECT_NE(readText(cache.leasePath(key)).find("\"pid\":" + std::to_string(child)),
	          std::string::npos);

	::kill(child, SIGKILL);
	ASSERT_EQ(waitExit(child), 1000 + SIGKILL); // reaped: the pid is gone
	EXPECT_EQ(cache.state(key), EntryState::Missing);
	auto taken = cache.tryLease(key, "parent");
	ASSERT_TRUE(taken) << taken.error().message;
	ASSERT_TRUE(*taken);
	EXPECT_TRUE((*taken)->held());
	EXPECT_EQ((*taken)->key(), key);
	const std::string lease = readText(cache.leasePath(key));
	EXPECT_NE(lease.find("\"pid\":" + std::to_string(::getpid())), std::string::npos) << lease;
	EXPECT_NE(lease.find("\"owner\":\"parent\""), std::string::npos) << lease;
	EXPECT_EQ(cache.state(key), EntryState::Running);
	taken->reset();
	EXPECT_FALSE(fs::exists(cache.leasePath(key)));
	EXPECT_EQ(cache.state(key), EntryState::Missing);
}

TEST_F(FieldCacheTest, LeaseWithOldHeartbeatIsTakenOver)
{
	FieldCache cache = openCache();
	const FieldKey key = keyOf(13);
	writeForeignLease(cache.leasePath(key), "elsewhere");
	ageFile(cache.leasePath(key), 120s);
	EXPECT_EQ(cache.state(key), EntryState::Missing);
	auto taken = cache.tryLease(key, "me");
	ASSERT_TRUE(taken) << taken.error().message;
	ASSERT_TRUE(*taken);
	EXPECT_NE(readText(cache.leasePath(key)).find("\"owner\":\"me\""), std::string::npos);
	EXPECT_LT(mtimeAge(cache.leasePath(key)), 60.0);

	// An unparsable lease (a holder killed while writing it) is judged by
	// its age alone.
	const FieldKey other = keyOf(14);
	fs::create_directories(cache.leasePath(other).parent_path());
	writeText(cache.leasePath(other), "{\"host\":");
	ageFile(cache.leasePath(other), 120s);
	auto again = cache.tryLease(other, "me");
	ASSERT_TRUE(again && *again);
}

TEST_F(FieldCacheTest, LiveLeaseIsNotTakenOver)
{
	FieldCache cache = openCache();
	// Another machine's lease, 30 s old: within the 60 s timeout.
	const FieldKey key = keyOf(15);
	writeForeignLease(cache.leasePath(key), "elsewhere");
	ageFile(cache.leasePath(key), 30s);
	EXPECT_EQ(cache.state(key), EntryState::Running);
	auto refused = cache.tryLease(key, "me");
	ASSERT_TRUE(refused) << refused.error().message;
	EXPECT_FALSE(*refused);
	EXPECT_NE(readText(cache.leasePath(key)).find("elsewhere"), std::string::npos);

	// A lease being written (empty, fresh).
	const FieldKey empty = keyOf(16);
	fs::create_directories(cache.leasePath(empty).parent_path());
	writeText(cache.leasePath(empty), "");
	auto refusedEmpty = cache.tryLease(empty, "me");
	ASSERT_TRUE(refusedEmpty && !*refusedEmpty);

	// This process's own lease, asked for again (by another thread, say).
	const FieldKey mine = keyOf(17);
	auto first = cache.tryLease(mine, "first");
	ASSERT_TRUE(first && *first);
	auto second = cache.tryLease(mine, "second");
	ASSERT_TRUE(second);
	EXPECT_FALSE(*second);
	// Released, it can be taken again.
	first->reset();
	auto third = cache.tryLease(mine, "third");
	ASSERT_TRUE(third && *third);

	// An owner text that is not UTF-8 is replaced, not refused.
	auto odd = cache.tryLease(keyOf(21), "bad \xff text");
	ASSERT_TRUE(odd) << odd.error().message;
	ASSERT_TRUE(*odd);
	EXPECT_NE(readText(cache.leasePath(keyOf(21))).find("\"owner\":\"bad "), std::string::npos);
}

TEST_F(FieldCacheTest, HeartbeatRenewsTheLeaseFile)
{
	FieldCacheOptions options;
	options.heartbeatInterval = 20ms;
	options.leaseTimeout = 1s;
	FieldCache cache = openCache(options);
	const FieldKey key = keyOf(18);
	auto lease = cache.tryLease(key, "beating");
	ASSERT_TRUE(lease && *lease);
	ageFile(cache.leasePath(key), 1h);
	ASSERT_GT(mtimeAge(cache.leasePath(key)), 3000.0);
	EXPECT_TRUE(waitFor([&] { return mtimeAge(cache.leasePath(key)) < 60.0; }))
	        << "the heartbeat did not renew the lease";
	EXPECT_TRUE((*lease)->held());
	// Renewed, it is live to others (a second cache handle here).
	auto other = FieldCache::open(dir_ / "cache", options);
	ASSERT_TRUE(other);
	auto refused = other->tryLease(key, "other");
	ASSERT_TRUE(refused);
	EXPECT_FALSE(*refused);
}

TEST_F(FieldCacheTest, FormerHolderDoesNotRemoveItsSuccessorsLease)
{
	FieldCacheOptions options;
	options.heartbeatInterval = 20ms;
	options.leaseTimeout = 1s;
	FieldCache cache = openCache(options);
	const FieldKey key = keyOf(19);
	auto lease = cache.tryLease(key, "former");
	ASSERT_TRUE(lease && *lease);
	// As if this holder had stalled past the timeout and another process
	// had taken the lease over: a different file under the lease's name.
	fs::remove(cache.leasePath(key));
	writeForeignLease(cache.leasePath(key), "successor");
	EXPECT_TRUE(waitFor([&] { return !(*lease)->held(); }));
	lease->reset();
	EXPECT_NE(readText(cache.leasePath(key)).find("successor"), std::string::npos);
}

TEST_F(FieldCacheTest, ConcurrentTakersOfAStaleLeaseHaveOneWinner)
{
	FieldCache cache = openCache();
	for (int round = 0; round < 20; ++round) {
		const FieldKey key = keyOf(100 + round);
		writeForeignLease(cache.leasePath(key), "crashed");
		ageFile(cache.leasePath(key), 120s);
		constexpr int kTakers = 8;
		std::latch start(kTakers);
		std::vector<std::optional<FieldLease>> won(kTakers);
		std::atomic<int> errors { 0 };
		std::vector<std::thread> takers;
		for (int t = 0; t < kTakers; ++t)
			takers.emplace_back([&, t] {
				start.arrive_and_wait();
				auto lease = cache.tryLease(key, "taker " + std::to_string(t));
				if (!lease)
					++errors;
				else
					won[static_cast<std::size_t>(t)] = std::move(*lease);
			});
		for (std::thread &t : takers)
			t.join();
		EXPECT_EQ(errors.load(), 0);
		EXPECT_EQ(std::count_if(won.begin(), won.end(),
		                        [](const auto &l) { return l.has_value(); }),
		          1)
		        << "round " << round;
		EXPECT_EQ(readText(cache.leasePath(key)).find("crashed"), std::string::npos);
	}
}

TEST_F(FieldCacheTest, BreakerLeftByAKilledTakerExpires)
{
	FieldCache cache = openCache();
	const FieldKey key = keyOf(20);
	writeForeignLease(cache.leasePath(key), "crashed");
	ageFile(cache.leasePath(key), 120s);
	const fs::path breaker = cache.leasePath(key).string() + ".tmp-break";
	writeText(breaker, "");
	// A fresh breaker: another taker is at work.
	auto busy = cache.tryLease(key, "me");
	ASSERT_TRUE(busy && !*busy);
	// An old one was left by a taker killed in between.
	ageFile(breaker, 120s);
	auto taken = cache.tryLease(key, "me");
	ASSERT_TRUE(taken && *taken);
	EXPECT_FALSE(fs::exists(breaker));
}

} // namespace
