// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Recycled frame buffers: at 1080p a fresh allocation per frame costs page
// faults on every byte; a pool hands back buffers the writer has finished with.
#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "timeslice/capture/source.h"

namespace timeslice::capture {

/// \brief A pool of equally sized frames. Frames hold a shared_ptr to the
/// pool, so the pool outlives every frame it handed out.
/// \context Thread-safe.
class FramePool : public std::enable_shared_from_this<FramePool>
{
public:
	/// \brief Frames of \p bytes bytes each.
	explicit FramePool(std::size_t bytes) : bytes_(bytes) {}

	/// \brief A frame with data.size() == bytes (contents undefined); it
	/// returns to the pool when the last FramePtr to it goes.
	std::shared_ptr<Frame> acquire()
	{
		std::unique_ptr<Frame> frame;
		{
			const std::lock_guard lock(mutex_);
			if (!free_.empty()) {
				frame = std::move(free_.back());
				free_.pop_back();
			}
		}
		if (!frame) {
			frame = std::make_unique<Frame>();
			frame->data.resize(bytes_);
		}
		auto self = shared_from_this();
		return std::shared_ptr<Frame>(frame.release(), [self](Frame *f) {
			self->release(std::unique_ptr<Frame>(f));
		});
	}

private:
	void release(std::unique_ptr<Frame> frame)
	{
		const std::lock_guard lock(mutex_);
		// Keep a bounded number: a queue's worth plus what is in flight.
		if (free_.size() < 64)
			free_.push_back(std::move(frame));
	}

	std::size_t bytes_;
	std::mutex mutex_;
	std::vector<std::unique_ptr<Frame>> free_;
};

} // namespace timeslice::capture
