// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/capture/recorder.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <ctime>
#include <deque>
#include <fstream>
#include <mutex>
#include <optional>
#include <system_error>
#include <thread>

#include <sys/statvfs.h>

namespace timeslice::capture {

namespace {

namespace fs = std::filesystem;
using core::JournalKind;
using core::JournalRecord;

/// Free space on the file system of \p dir; an error when statvfs fails
/// (which must not read as a full disk).
Result<std::uint64_t> freeBytesAt(const fs::path &dir)
{
	struct statvfs s {
	};
	if (::statvfs(dir.c_str(), &s) != 0)
		return core::makeError(ErrorCode::IoError,
		                       dir.string() + ": cannot read the free space (" +
		                               std::system_category().message(errno) + ")");
	return static_cast<std::uint64_t>(s.f_bavail) * static_cast<std::uint64_t>(s.f_frsize);
}

std::string utcNow()
{
	const std::time_t now = std::time(nullptr);
	std::tm tm {};
	::gmtime_r(&now, &tm);
	char text[32];
	std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &tm);
	return text;
}

std::string megabytes(std::uint64_t bytes)
{
	return std::to_string(bytes / 1'000'000) + " MB";
}

/// Whichever cause comes first stops the take, and names it.
class StopFlag
{
public:
	void request(const std::string &reason)
	{
		{
			const std::lock_guard lock(mutex_);
			if (!stop_.load())
				reason_ = reason;
			stop_.store(true);
		}
		wake_.notify_all();
	}
	bool requested() const { return stop_.load(); }
	std::string reason() const
	{
		const std::lock_guard lock(mutex_);
		return reason_;
	}
	/// Waits up to \p timeout for a stop request or a notify().
	void waitFor(std::chrono::milliseconds timeout)
	{
		std::unique_lock lock(mutex_);
		wake_.wait_for(lock, timeout, [&] { return stop_.load() || notified_; });
		notified_ = false;
	}
	void notify()
	{
		{
			const std::lock_guard lock(mutex_);
			notified_ = true;
		}
		wake_.notify_all();
	}

private:
	mutable std::mutex mutex_;
	std::condition_variable wake_;
	std::atomic<bool> stop_ { false };
	bool notified_ = false;
	std::string reason_;
};

/// A queued item: a frame to write, or a frame dropped at a full queue
/// (journalled in arrival order, so sequence gaps are counted right).
struct Item {
	FramePtr frame;
	JournalRecord dropped;
};

struct CameraRun {
	std::unique_ptr<Source> source;
	core::TakeCameraWriter *writer = nullptr;
	std::size_t capacity = 16;
	bool waitForSpace = false; ///< The source is not live: wait rather than drop.

	std::mutex mutex;
	std::condition_variable ready;
	std::condition_variable space; // a queued frame was taken
	std::deque<Item> queue; // guarded by mutex
	std::size_t queuedFrames = 0; // guarded by mutex
	bool captureDone = false; // guarded by mutex
	const char *endReason = "stopped"; // guarded by mutex; why capture ended
	std::string lostMessage; // guarded by mutex
	std::int64_t lostHostNs = 0; // guarded by mutex

	std::atomic<std::uint64_t> frames { 0 };
	std::atomic<std::uint64_t> dropped { 0 };
	std::atomic<std::uint64_t> gaps { 0 };
	std::atomic<std::uint64_t> bytes { 0 };
	std::atomic<std::size_t> depth { 0 };
	std::atomic<bool> lost { false };
	// First and latest frame's clocks, for the drift against the others.
	std::atomic<std::int64_t> firstDeviceNs { 0 }, firstHostNs { 0 };
	std::atomic<std::int64_t> lastDeviceNs { 0 }, lastHostNs { 0 };
	std::atomic<bool> seen { false };

	std::mutex previewMutex;
	FramePtr preview; // guarded by previewMutex; the latest frame not yet shown

	std::vector<JournalRecord> records; // writer thread only, until joined
	std::vector<std::string> errors; // writer thread only, until joined
	std::chrono::milliseconds syncInterval { 200 };
};

void captureLoop(CameraRun &cam, StopFlag &stop, std::int64_t startNs, std::int64_t durationNs,
                 std::uint64_t maxFrames, bool preview)
{
	std::uint64_t delivered = 0;
	const char *why = "stopped";
	while (!stop.requested()) {
		auto next = cam.source->next();
		if (!next) {
			if (next.error().code != ErrorCode::Cancelled) {
				const std::lock_guard lock(cam.mutex);
				cam.lostMessage = next.error().message;
				cam.lostHostNs = hostNowNs();
				cam.lost.store(true);
				why = "lost";
			}
			break;
		}
		FramePtr frame = std::move(*next);
		if (!frame) {
			why = "end of stream";
			break;
		}
		// The duration is measured on the host clock at arrival, per frame,
		// so a take of D seconds at R frames/s holds D * R frames however
		// coarsely the status loop wakes.
		if (durationNs > 0 && frame->hostNs - startNs >= durationNs) {
			why = "duration";
			break;
		}
		{
			std::unique_lock lock(cam.mutex);
			// A source that waits for its reader loses nothing by waiting;
			// the timeout rechecks the stop request.
			while (cam.waitForSpace && cam.queuedFrames >= cam.capacity &&
			       !stop.requested())
				cam.space.wait_for(lock, std::chrono::milliseconds(20));
			if (cam.queuedFrames < cam.capacity) {
				cam.queue.push_back(Item { frame, {} });
				++cam.queuedFrames;
			} else {
				cam.queue.push_back(Item {
				        nullptr,
				        JournalRecord { JournalKind::Dropped, frame->sequence,
				                        frame->deviceNs, frame->hostNs, 0, 0 } });
				cam.dropped.fetch_add(1);
			}
			cam.depth.store(cam.queuedFrames);
		}
		cam.ready.notify_one();
		if (!cam.seen.load()) {
			cam.firstDeviceNs.store(frame->deviceNs);
			cam.firstHostNs.store(frame->hostNs);
			cam.seen.store(true);
		}
		cam.lastDeviceNs.store(frame->deviceNs);
		cam.lastHostNs.store(frame->hostNs);
		if (preview) {
			// Only a pointer changes hands here; the preview thread does the rest.
			const std::lock_guard lock(cam.previewMutex);
			cam.preview = frame;
		}
		if (maxFrames > 0 && ++delivered >= maxFrames) {
			why = "max frames";
			break;
		}
	}
	{
		const std::lock_guard lock(cam.mutex);
		cam.captureDone = true;
		cam.endReason = why;
	}
	cam.ready.notify_one();
	stop.notify();
}

/// A write error of \p cam: kept for the manifest, and the take stopped.
void writeFailed(CameraRun &cam, StopFlag &stop, bool &failed, const core::Error &error)
{
	failed = true;
	cam.errors.push_back(error.message);
	stop.request("write failed: " + error.message);
}

/// The next item of \p cam's queue, waiting for one; while it waits longer
/// than \p idle the writer syncs what it wrote on schedule. None once the
/// capture has ended and the queue is empty.
std::optional<Item> nextItem(CameraRun &cam, StopFlag &stop, bool &failed,
                             std::chrono::milliseconds idle)
{
	Item item;
	{
		std::unique_lock lock(cam.mutex);
		while (cam.queue.empty() && !cam.captureDone)
			if (!cam.ready.wait_for(
			            lock, idle,
			            [&] { return !cam.queue.empty() || cam.captureDone; }) &&
			    cam.writer && !failed) {
				lock.unlock();
				if (auto ok = cam.writer->syncIfDue(); !ok)
					writeFailed(cam, stop, failed, ok.error());
				lock.lock();
			}
		if (cam.queue.empty())
			return std::nullopt;
		item = std::move(cam.queue.front());
		cam.queue.pop_front();
		if (item.frame)
			--cam.queuedFrames;
		cam.depth.store(cam.queuedFrames);
	}
	cam.space.notify_one();
	return item;
}

/// Stores \p item (a frame, or a drop the capture thread recorded) through
/// \p cam's writer; \p record is its journal record, with the frame's
/// offset and size once written (an FFV1 packet's size is known once it is
/// encoded).
Result<void> storeItem(CameraRun &cam, const Item &item, JournalRecord &record)
{
	if (!item.frame)
		return cam.writer->recordDropped(record.sequence, record.deviceNs, record.hostNs);
	auto written = cam.writer->writeFrame(record.sequence, record.deviceNs, record.hostNs,
	                                      item.frame->data.data(), item.frame->data.size());
	if (!written)
		return std::unexpected(written.error());
	record = *written;
	return {};
}

/// Stops the take when the free space under \p takeDir falls below \p
/// floor; a free space that cannot be read is not a full disk: it is said
/// once (\p warned), and the take goes on.
void watchFreeSpace(CameraRun &cam, StopFlag &stop, const fs::path &takeDir, std::uint64_t floor,
                    bool &warned)
{
	const auto free = freeBytesAt(takeDir);
	if (!free && !warned) {
		cam.errors.push_back(free.error().message);
		warned = true;
	} else if (free && *free < floor) {
		stop.request("free space on " + takeDir.string() + " fell to " + megabytes(*free) +
		             ", below the floor of " + megabytes(floor));
	}
}

void writerLoop(CameraRun &cam, StopFlag &stop, const fs::path &takeDir, std::uint64_t floor)
{
	bool failed = false;
	bool haveLast = false;
	std::uint64_t last = 0;
	// A writer that idles still syncs what it wrote on schedule.
	const auto idle = std::max(cam.syncInterval, std::chrono::milliseconds(10));
	bool warnedFree = false;
	while (auto item = nextItem(cam, stop, failed, idle)) {
		JournalRecord record = item->frame ? JournalRecord { JournalKind::Frame,
			                                             item->frame->sequence,
			                                             item->frame->deviceNs,
			                                             item->frame->hostNs,
			                                             0,
			                                             0 }
		                                   : item->dropped;
		if (haveLast && record.sequence > last + 1)
			cam.gaps.fetch_add(record.sequence - last - 1);
		haveLast = true;
		last = std::max(last, record.sequence);
		// After a write error nothing more reaches the disk; this item and
		// what is still queued are journalled (in memory) as dropped.
		auto journalDropped = [&] {
			cam.records.push_back(JournalRecord { JournalKind::Dropped, record.sequence,
			                                      record.deviceNs, record.hostNs, 0,
			                                      0 });
			if (item->frame)
				cam.dropped.fetch_add(1);
		};
		if (failed) {
			journalDropped();
			continue;
		}
		if (!cam.writer) { // monitor only: the frame is seen, not kept
			cam.records.push_back(record);
			if (item->frame) {
				cam.frames.fetch_add(1);
				cam.bytes.fetch_add(item->frame->data.size());
			}
			continue;
		}
		if (auto ok = storeItem(cam, *item, record); !ok) {
			writeFailed(cam, stop, failed, ok.error());
			journalDropped();
			continue;
		}
		cam.records.push_back(record);
		if (item->frame) {
			cam.frames.fetch_add(1);
			cam.bytes.fetch_add(record.size);
			if (floor > 0)
				watchFreeSpace(cam, stop, takeDir, floor, warnedFree);
		}
	}
	// Whatever was acknowledged reaches the disk before the take is closed.
	if (cam.writer && !failed)
		if (auto ok = cam.writer->sync(); !ok)
			writeFailed(cam, stop, failed, ok.error());
}

core::TakeManifest initialManifest(const Rig &rig, const fs::path &takeDir,
                                   const RecorderOptions &options)
{
	core::TakeManifest m;
	m.name = options.takeName.empty() ? takeDir.filename().string() : options.takeName;
	m.startTimeUtc = utcNow();
	m.startHostNs = hostNowNs();
	m.storage = rig.recording.codec;
	m.rigFile = rig.file.string();
	m.rigSnapshot = rig.text;
	m.slate = options.slate;
	for (const auto &c : rig.cameras) {
		core::TakeCamera t;
		t.id = c.id;
		t.backend = c.backend;
		t.device = c.device;
		t.format = c.format;
		t.width = c.width;
		t.height = c.height;
		t.rate = c.rate;
		t.position = c.angleDeg ? *c.angleDeg : c.position;
		t.positionY = c.angleDeg ? std::nullopt : c.positionY;
		t.positionGiven = c.positionGiven;
		t.exposureUs = c.exposureUs;
		m.cameras.push_back(t);
	}
	return m;
}

/// Delivers the latest frame of each camera every \p interval until \p done.
class PreviewThread
{
public:
	PreviewThread(std::vector<std::unique_ptr<CameraRun>> &cams, const RecorderOptions &options)
	{
		if (!options.onPreview)
			return;
		const auto interval =
		        std::max(options.previewInterval, std::chrono::milliseconds(1));
		thread_ = std::jthread([this, &cams, &options, interval] {
			for (;;) {
				{
					std::unique_lock lock(mutex_);
					if (wake_.wait_for(lock, interval, [&] { return done_; }))
						return;
				}
				for (std::size_t i = 0; i < cams.size(); ++i) {
					FramePtr frame;
					{
						const std::lock_guard lock(cams[i]->previewMutex);
						frame = std::move(cams[i]->preview);
						cams[i]->preview = nullptr;
					}
					if (frame)
						options.onPreview(i, frame);
				}
			}
		});
	}
	PreviewThread(const PreviewThread &) = delete;
	PreviewThread &operator=(const PreviewThread &) = delete;
	~PreviewThread() { finish(); }
	void finish()
	{
		{
			const std::lock_guard lock(mutex_);
			done_ = true;
		}
		wake_.notify_all();
		if (thread_.joinable())
			thread_.join();
	}

private:
	std::mutex mutex_;
	std::condition_variable wake_;
	bool done_ = false;
	std::jthread thread_;
};

/// Each camera's slip of arrival against its device clock, less the median.
std::vector<double> driftsMs(const std::vector<std::unique_ptr<CameraRun>> &cams)
{
	std::vector<double> slip(cams.size(), 0.0);
	std::vector<double> seen;
	for (std::size_t i = 0; i < cams.size(); ++i) {
		const CameraRun &c = *cams[i];
		if (!c.seen.load())
			continue;
		slip[i] = static_cast<double>((c.lastHostNs.load() - c.firstHostNs.load()) -
		                              (c.lastDeviceNs.load() - c.firstDeviceNs.load())) /
		          1e6;
		seen.push_back(slip[i]);
	}
	if (seen.empty())
		return slip;
	std::sort(seen.begin(), seen.end());
	const double median = seen.size() % 2
	                              ? seen[seen.size() / 2]
	                              : (seen[seen.size() / 2 - 1] + seen[seen.size() / 2]) / 2;
	for (std::size_t i = 0; i < cams.size(); ++i)
		if (cams[i]->seen.load())
			slip[i] -= median;
	return slip;
}

using Cameras = std::vector<std::unique_ptr<CameraRun>>;

/// A take is never overwritten: \p takeDir must not exist (the recorder
/// holding it is named when there is one).
Result<void> checkNewTake(const fs::path &takeDir)
{
	std::error_code ec;
	if (!fs::exists(takeDir, ec))
		return {};
	if (const auto who = core::takeRecorder(takeDir))
		return core::makeError(ErrorCode::Busy,
		                       takeDir.string() +
		                               ": another recorder is writing this take (" + *who +
		                               ")");
	return core::makeError(ErrorCode::InvalidArgument,
	                       takeDir.string() + ": exists already; a take is never overwritten");
}

/// Every camera of \p rig opened (none started): one that cannot be opened
/// fails them all.
Result<Cameras> openCameras(const Rig &rig, const RecorderOptions &options)
{
	Cameras cams;
	for (const auto &config : rig.cameras) {
		auto source = openSource(config);
		if (!source)
			return std::unexpected(source.error());
		auto cam = std::make_unique<CameraRun>();
		cam->source = std::move(*source);
		cam->waitForSpace = !cam->source->capabilities().live;
		cam->capacity = static_cast<std::size_t>(
		        options.queueDepth > 0 ? options.queueDepth : rig.recording.queueDepth);
		cam->syncInterval = std::chrono::milliseconds(rig.recording.syncIntervalMs);
		cams.push_back(std::move(cam));
	}
	return cams;
}

/// The nearest folder of \p path that exists (where the free space is
/// measured before the take's folder is made).
fs::path existingAncestor(const fs::path &path)
{
	std::error_code ec;
	fs::path existing = path;
	while (!existing.empty() && !fs::exists(existing, ec))
		existing = existing.parent_path();
	return existing.empty() ? fs::path(".") : existing;
}

/// At least \p floor bytes free where the take will be (\p existing: its
/// nearest existing folder); a floor of 0 checks nothing.
Result<void> checkFreeSpace(const fs::path &existing, std::uint64_t floor)
{
	if (floor == 0)
		return {};
	const auto free = freeBytesAt(existing);
	if (!free)
		return std::unexpected(free.error());
	if (*free < floor)
		return core::makeError(ErrorCode::IoError,
		                       "only " + megabytes(*free) + " free on " +
		                               existing.string() + ", below the floor of " +
		                               megabytes(floor) +
		                               " (recording.min_free_mb); nothing recorded");
	return {};
}

/// Starts every camera; when one fails, those started are stopped again.
Result<void> startCameras(const Cameras &cams, const Rig &rig)
{
	for (std::size_t i = 0; i < cams.size(); ++i)
		if (auto ok = cams[i]->source->start(); !ok) {
			for (std::size_t k = 0; k < i; ++k)
				cams[k]->source->stop();
			return core::makeError(ErrorCode::IoError,
			                       "camera '" + rig.cameras[i].id +
			                               "' did not start: " + ok.error().message);
		}
	return {};
}

/// What the status line shows: per camera its counts since the last status,
/// \p dt seconds ago (\p lastFrames and \p lastBytes are updated).
RecorderStatus statusNow(const Cameras &cams, const Rig &rig, std::int64_t startNs, double dt,
                         std::vector<std::uint64_t> &lastFrames, std::uint64_t &lastBytes)
{
	RecorderStatus status;
	status.elapsedS = static_cast<double>(hostNowNs() - startNs) / 1e9;
	const std::vector<double> drift = driftsMs(cams);
	std::uint64_t bytes = 0;
	for (std::size_t i = 0; i < cams.size(); ++i) {
		CameraStatus s;
		s.id = rig.cameras[i].id;
		s.frames = cams[i]->frames.load();
		s.dropped = cams[i]->dropped.load();
		s.sequenceGaps = cams[i]->gaps.load();
		s.queueDepth = cams[i]->depth.load();
		s.fps = static_cast<double>(s.frames - lastFrames[i]) / dt;
		s.driftMs = drift[i];
		s.lost = cams[i]->lost.load();
		if (s.lost) {
			const std::lock_guard lock(cams[i]->mutex);
			s.error = cams[i]->lostMessage;
		}
		lastFrames[i] = s.frames;
		bytes += cams[i]->bytes.load();
		status.cameras.push_back(s);
	}
	status.diskMBps = static_cast<double>(bytes - lastBytes) / 1e6 / dt;
	lastBytes = bytes;
	return status;
}

/// Waits until every camera's capture has ended or something stops the
/// take, reporting the status every options.statusInterval; the capture
/// threads stop themselves at the duration, this loop only notices.
/// \p freeSpaceAt is where the status line measures the free space.
void superviseTake(const Cameras &cams, const Rig &rig, const RecorderOptions &options,
                   StopFlag &stop, std::int64_t startNs, const fs::path &freeSpaceAt)
{
	const auto tick = std::min(options.statusInterval, std::chrono::milliseconds(100));
	auto lastStatus = std::chrono::steady_clock::now();
	std::vector<std::uint64_t> lastFrames(cams.size(), 0);
	std::uint64_t lastBytes = 0;
	for (;;) {
		stop.waitFor(tick);
		bool allDone = true;
		for (auto &cam : cams) {
			const std::lock_guard lock(cam->mutex);
			allDone = allDone && cam->captureDone;
		}
		if (allDone || stop.requested())
			return;
		if (options.stopRequested && options.stopRequested()) {
			stop.request("interrupted");
			return;
		}
		const auto now = std::chrono::steady_clock::now();
		if (options.onStatus && now - lastStatus >= options.statusInterval) {
			const double dt = std::chrono::duration<double>(now - lastStatus).count();
			RecorderStatus status =
			        statusNow(cams, rig, startNs, dt, lastFrames, lastBytes);
			status.freeBytes = freeBytesAt(freeSpaceAt).value_or(0);
			options.onStatus(status);
			lastStatus = now;
		}
	}
}

/// Why the take ended: what stopped it, or else the cause every camera
/// ended by (a lost camera aside), or "all cameras finished".
std::string endReason(const StopFlag &stop, const Cameras &cams)
{
	if (std::string reason = stop.reason(); !reason.empty())
		return reason;
	std::string common;
	for (auto &cam : cams) {
		const std::lock_guard lock(cam->mutex);
		const std::string why = cam->endReason;
		if (why == "lost")
			continue;
		common = common.empty() || common == why ? why : "mixed";
	}
	return common.empty() || common == "mixed" ? "all cameras finished" : common;
}

/// Records with the cameras started: a capture and a writer thread per
/// camera (the writers stop the take below \p writerFloor bytes free, 0:
/// never), the preview, and the supervision until the take ends; returns
/// why it ended, with every thread joined.
std::string runTake(Cameras &cams, const Rig &rig, const RecorderOptions &options,
                    const fs::path &takeDir, std::int64_t startNs, std::uint64_t writerFloor,
                    const fs::path &freeSpaceAt)
{
	StopFlag stop;
	const auto durationNs = static_cast<std::int64_t>(options.durationS * 1e9);
	const bool preview = static_cast<bool>(options.onPreview);
	std::vector<std::jthread> threads;
	for (auto &cam : cams) {
		CameraRun *c = cam.get();
		threads.emplace_back([c, &stop, startNs, durationNs, &options, preview] {
			captureLoop(*c, stop, startNs, durationNs, options.maxFramesPerCamera,
			            preview);
		});
		threads.emplace_back([c, &stop, &takeDir, writerFloor] {
			writerLoop(*c, stop, takeDir, writerFloor);
		});
	}
	PreviewThread previewThread(cams, options);
	superviseTake(cams, rig, options, stop, startNs, freeSpaceAt);
	const std::string reason = endReason(stop, cams);
	stop.request(reason);
	for (auto &cam : cams)
		cam->source->stop();
	threads.clear(); // joins capture and writer threads
	previewThread.finish();
	return reason;
}

/// After the threads have joined: each camera's statistics, gaps and sound
/// into \p manifest (a lost camera journalled as lost), and every error met
/// on the way. Returns whether a camera was lost.
bool finishCameras(Cameras &cams, core::TakeManifest &manifest, const fs::path &takeDir,
                   bool monitor, std::vector<std::string> &errors)
{
	bool anyLost = false;
	for (std::size_t i = 0; i < cams.size(); ++i) {
		CameraRun &cam = *cams[i];
		core::TakeCamera &t = manifest.cameras[i];
		for (const auto &e : cam.errors)
			errors.push_back("camera '" + t.id + "': " + e);
		if (cam.lost.load()) {
			anyLost = true;
			// Journalled so a repair after a crash still knows; the device's
			// message lives in the manifest.
			Result<void> ok;
			if (cam.writer) {
				ok = cam.writer->recordLost(cam.lostHostNs);
				if (ok)
					ok = cam.writer->sync();
			}
			if (!ok)
				errors.push_back("camera '" + t.id + "': " + ok.error().message);
			cam.records.push_back(
			        JournalRecord { JournalKind::Lost, 0, 0, cam.lostHostNs, 0, 0 });
			t.gaps = { core::TakeGap { 0, 0, cam.lostHostNs,
				                   "lost: " + cam.lostMessage } };
		}
		core::statsFromJournal(cam.records, t);
		// A device with sound (a video file) keeps it beside the frames,
		// for aligning cameras in time by cross-correlation.
		if (monitor)
			continue;
		if (auto track = cam.source->audio(); track && track->channels > 0) {
			if (auto ok = writeWav(takeDir / t.id / "audio.wav", *track); !ok)
				errors.push_back("camera '" + t.id + "': " + ok.error().message);
			else
				t.audioStartNs = track->startNs;
		}
	}
	return anyLost;
}

} // namespace

Result<TakeSummary> record(const Rig &rig, const fs::path &takeDir, const RecorderOptions &options)
{
	const core::Validation valid = rig.validate();
	if (!valid.ok())
		return core::makeError(ErrorCode::InvalidArgument, valid.message);
	const bool monitor = options.monitorOnly;
	if (!monitor)
		if (auto ok = checkNewTake(takeDir); !ok)
			return std::unexpected(ok.error());
	const std::uint64_t floor = options.minFreeBytes >= 0
	                                    ? static_cast<std::uint64_t>(options.minFreeBytes)
	                                    : rig.recording.minFreeMb * 1'000'000;

	// Open everything before creating anything: a camera that cannot be
	// opened leaves no take behind and starts no other camera.
	auto opened = openCameras(rig, options);
	if (!opened)
		return std::unexpected(opened.error());
	Cameras &cams = *opened;
	const fs::path existing =
	        existingAncestor(takeDir.has_parent_path() ? takeDir.parent_path() : fs::path("."));
	if (!monitor)
		if (auto ok = checkFreeSpace(existing, floor); !ok)
			return std::unexpected(ok.error());

	core::TakeManifest manifest = initialManifest(rig, takeDir, options);
	std::unique_ptr<core::TakeWriter> writer;
	if (!monitor) {
		core::TakeWriterOptions durability;
		durability.syncInterval = std::chrono::milliseconds(rig.recording.syncIntervalMs);
		auto created = core::TakeWriter::create(takeDir, manifest, durability);
		if (!created)
			return std::unexpected(created.error());
		writer = std::move(*created);
		for (std::size_t i = 0; i < cams.size(); ++i)
			cams[i]->writer = &writer->camera(i);
	}

	// The take's clock starts before the first camera does: a camera that
	// takes long to start (a network camera) loses its first frames, the
	// others do not gain extra ones.
	const std::int64_t startNs = hostNowNs();
	if (auto started = startCameras(cams, rig); !started) {
		if (writer) {
			writer.reset();
			std::error_code ec;
			fs::remove_all(takeDir, ec); // it holds no frame yet
		}
		return std::unexpected(started.error());
	}

	std::string reason = runTake(cams, rig, options, takeDir, startNs, monitor ? 0 : floor,
	                             monitor ? existing : takeDir);
	std::vector<std::string> errors;
	const bool anyLost = finishCameras(cams, manifest, takeDir, monitor, errors);
	if (anyLost && !reason.starts_with("free space") && !reason.starts_with("write failed"))
		reason += " (a camera was lost; see its gaps)";
	manifest.complete = true;
	manifest.stopReason = reason;
	manifest.errors = errors;
	manifest.syncIntervalMs = rig.recording.syncIntervalMs;
	if (monitor)
		return TakeSummary { {}, manifest };
	if (auto ok = writer->writeManifest(manifest); !ok)
		return std::unexpected(ok.error());
	return TakeSummary { takeDir, manifest };
}

Result<void> writeWav(const fs::path &path, const AudioTrack &track)
{
	std::ofstream out(path, std::ios::binary | std::ios::trunc);
	auto u32 = [&](std::uint32_t v) { out.write(reinterpret_cast<const char *>(&v), 4); };
	auto u16 = [&](std::uint16_t v) { out.write(reinterpret_cast<const char *>(&v), 2); };
	const auto dataBytes = static_cast<std::uint32_t>(track.samples.size() * sizeof(float));
	const auto channels = static_cast<std::uint16_t>(track.channels);
	const auto rate = static_cast<std::uint32_t>(track.sampleRate);
	out.write("RIFF", 4);
	u32(36 + dataBytes);
	out.write("WAVEfmt ", 8);
	u32(16);
	u16(3); // IEEE float
	u16(channels);
	u32(rate);
	u32(rate * channels * 4);
	u16(static_cast<std::uint16_t>(channels * 4));
	u16(32);
	out.write("data", 4);
	u32(dataBytes);
	out.write(reinterpret_cast<const char *>(track.samples.data()), dataBytes);
	out.close(); // flushes: a full disk shows here, not before
	if (!out) {
		std::error_code ec;
		fs::remove(path, ec); // never left half-written as if it were whole
		return core::makeError(ErrorCode::IoError, path.string() + ": cannot write audio");
	}
	return {};
}

} // namespace timeslice::capture
