// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Writing to a file descriptor until every byte is out: the one loop that
// core's journals, field cache and atomic text files and effects' clip and
// shot files share. Private to the project (target timeslice_core_internal).
#pragma once

#include <cstddef>
#include <cstdint>

namespace timeslice::core::internal {

/// \brief Writes all of \p size bytes of \p data to \p fd, retrying short
/// writes and EINTR.
/// \param[out] err errno of the write that failed (EIO for one that wrote
///             nothing).
/// \return False when a write failed.
bool writeAll(int fd, const std::uint8_t *data, std::size_t size, int &err);

/// \brief writeAll(), then fsync(): 0 when both succeeded, else the errno
/// of the first that failed.
int writeAllAndSync(int fd, const std::uint8_t *data, std::size_t size);

} // namespace timeslice::core::internal
