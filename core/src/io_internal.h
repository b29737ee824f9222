// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// File helpers shared by image_io.cpp and field_io.cpp: existence checks
// with messages that name the file, OpenImageIO input opening, and atomic
// writes (temporary sibling file, then rename into place).
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include <OpenImageIO/imageio.h>

#include "timeslice/core/result.h"

namespace timeslice::core::internal {

/// \brief Checks that \p path is an existing, non-empty, readable regular file.
/// \retval ErrorCode::NotFound The file does not exist.
/// \retval ErrorCode::InvalidData It is a directory or other non-file, or empty.
/// \retval ErrorCode::IoError It exists but cannot be opened for reading.
Result<void> checkReadableFile(const std::filesystem::path &path);

/// \brief Opens \p path through OpenImageIO after checkReadableFile(), and
/// rejects volume and deep images.
/// \retval ErrorCode::InvalidData OpenImageIO does not recognise the content.
Result<std::unique_ptr<OIIO::ImageInput>> openImageInput(const std::filesystem::path &path);

/// \brief A temporary name in the same folder as \p path, unique per process
/// and call: ".<stem>.tmp-<pid>-<n><ext>" (the extension stays last).
std::filesystem::path temporarySibling(const std::filesystem::path &path);

/// \brief Checks that the folder that would hold \p path exists.
/// \retval ErrorCode::IoError It does not; the message names \p path.
Result<void> checkOutputFolder(const std::filesystem::path &path);

/// \brief Renames \p temporary onto \p path; removes \p temporary on failure.
/// \retval ErrorCode::IoError The rename failed; the message names \p path.
Result<void> commitTemporary(const std::filesystem::path &temporary,
                             const std::filesystem::path &path);

/// \brief Writes one image through OpenImageIO atomically.
///
/// The format plugin is chosen from \p path's extension; the pixels are
/// written to temporarySibling(path) and renamed into place.
/// \param[in] spec Size, channel count, names and file data type.
/// \param[in] format Type of the samples in \p data.
/// \param[in] data First pixel; channels interleaved.
/// \param[in] ystride Bytes from one row to the next.
/// \retval ErrorCode::InvalidArgument No plugin writes \p path's extension.
/// \retval ErrorCode::IoError Writing failed; nothing is left behind.
Result<void> writeImageAtomic(const std::filesystem::path &path, const OIIO::ImageSpec &spec,
                              OIIO::TypeDesc format, const void *data, OIIO::stride_t ystride);

/// \brief Writes \p text to \p path atomically: a temporary sibling,
/// fsync, then rename into place.
/// \retval ErrorCode::IoError Writing failed (the message names \p path and
///         the system's reason); nothing is left behind.
Result<void> writeTextAtomic(const std::filesystem::path &path, const std::string &text);

/// \brief The whole of \p path as text; \p ok says whether it could be opened.
std::string readText(const std::filesystem::path &path, bool &ok);

/// \brief OIIO::geterror() with a fallback text when it is empty.
std::string globalOiioError();

} // namespace timeslice::core::internal
