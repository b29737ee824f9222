// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "io_internal.h"

#include "timeslice/core/internal/file_io.h"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

namespace timeslice::core::internal {

namespace fs = std::filesystem;

bool writeAll(int fd, const std::uint8_t *data, std::size_t size, int &err)
{
	while (size > 0) {
		const ssize_t n = ::write(fd, data, size);
		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0) {
			err = n < 0 ? errno : EIO;
			return false;
		}
		data += n;
		size -= static_cast<std::size_t>(n);
	}
	return true;
}

int writeAllAndSync(int fd, const std::uint8_t *data, std::size_t size)
{
	int err = 0;
	if (!writeAll(fd, data, size, err))
		return err;
	return ::fsync(fd) == 0 ? 0 : errno;
}

Result<void> writeTextAtomic(const fs::path &path, const std::string &text)
{
	const fs::path tmp = temporarySibling(path);
	const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write (" + std::strerror(errno) + ")");
	int err = writeAllAndSync(fd, reinterpret_cast<const std::uint8_t *>(text.data()),
	                          text.size());
	::close(fd);
	if (err != 0) {
		std::error_code ec;
		fs::remove(tmp, ec);
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write (" + std::strerror(err) + ")");
	}
	return commitTemporary(tmp, path);
}

std::string readText(const fs::path &path, bool &ok)
{
	std::ifstream in(path, std::ios::binary);
	ok = static_cast<bool>(in);
	std::ostringstream s;
	s << in.rdbuf();
	return s.str();
}

std::string globalOiioError()
{
	std::string message = OIIO::geterror();
	return message.empty() ? std::string("unknown OpenImageIO error") : message;
}

Result<void> checkReadableFile(const fs::path &path)
{
	std::error_code ec;
	const fs::file_status status = fs::status(path, ec);
	if (status.type() == fs::file_type::not_found)
		return makeError(ErrorCode::NotFound, path.string() + ": no such file");
	if (ec)
		return makeError(ErrorCode::IoError, path.string() + ": " + ec.message());
	if (status.type() == fs::file_type::directory)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": is a directory, not a file");
	if (status.type() != fs::file_type::regular)
		return makeError(ErrorCode::InvalidData, path.string() + ": not a regular file");
	const std::uintmax_t size = fs::file_size(path, ec);
	if (ec)
		return makeError(ErrorCode::IoError, path.string() + ": " + ec.message());
	if (size == 0)
		return makeError(ErrorCode::InvalidData, path.string() + ": empty file (0 bytes)");
	// OpenImageIO reports an unreadable file as "not an image"; say what it is.
	std::ifstream probe(path, std::ios::binary);
	if (!probe)
		return makeError(ErrorCode::IoError, path.string() + ": cannot open for reading");
	return {};
}

Result<std::unique_ptr<OIIO::ImageInput>> openImageInput(const fs::path &path)
{
	if (auto ok = checkReadableFile(path); !ok)
		return std::unexpected(ok.error());
	// Keep colour values under alpha as stored: by default OpenImageIO
	// premultiplies unassociated alpha (PNG, TIFF), which would darken
	// transparent pixels once alpha is dropped.
	OIIO::ImageSpec config;
	config.attribute("oiio:UnassociatedAlpha", 1);
	auto in = OIIO::ImageInput::open(path.string(), &config);
	if (!in)
		return makeError(ErrorCode::InvalidData, path.string() +
		                                                 ": not a readable image (" +
		                                                 globalOiioError() + ")");
	const OIIO::ImageSpec &spec = in->spec();
	if (spec.deep || spec.depth > 1)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": deep and volume images are not supported");
	if (spec.nchannels < 1)
		return makeError(ErrorCode::InvalidData, path.string() + ": image has no channels");
	return in;
}

fs::path temporarySibling(const fs::path &path)
{
	static std::atomic<unsigned> counter { 0 };
	const unsigned n = counter.fetch_add(1, std::memory_order_relaxed);
	// Appended piece by piece: GCC 12 reports a false -Wrestrict for "." + string.
	std::string name(1, '.');
	name += path.stem().string();
	name += ".tmp-";
	name += std::to_string(::getpid());
	name += '-';
	name += std::to_string(n);
	name += path.extension().string();
	return path.parent_path() / name;
}

Result<void> checkOutputFolder(const fs::path &path)
{
	const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
	std::error_code ec;
	if (!fs::is_directory(folder, ec))
		return makeError(ErrorCode::IoError, path.string() + ": cannot write, folder " +
		                                             folder.string() + " does not exist");
	if (path.filename().empty())
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write, no file name");
	return {};
}

Result<void> commitTemporary(const fs::path &temporary, const fs::path &path)
{
	std::error_code ec;
	fs::rename(temporary, path, ec);
	if (ec) {
		std::error_code ignored;
		fs::remove(temporary, ignored);
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot move the written file into place (" +
		                         ec.message() + ")");
	}
	return {};
}

Result<void> writeImageAtomic(const fs::path &path, const OIIO::ImageSpec &spec,
                              OIIO::TypeDesc format, const void *data, OIIO::stride_t ystride)
{
	if (auto ok = checkOutputFolder(path); !ok)
		return ok;
	// The plugin is picked from the final name, so the temporary name's
	// spelling cannot change the format.
	auto out = OIIO::ImageOutput::create(path.string());
	if (!out)
		return makeError(ErrorCode::InvalidArgument,
		                 path.string() + ": no image format for this extension (" +
		                         globalOiioError() + ")");
	const fs::path temporary = temporarySibling(path);
	auto fail = [&](const std::string &what) -> Result<void> {
		std::string detail = out->geterror();
		if (detail.empty())
			detail = OIIO::geterror();
		out.reset(); // closes the file before it is removed
		std::error_code ignored;
		fs::remove(temporary, ignored);
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write, " + what +
		                         (detail.empty() ? "" : " (" + detail + ")"));
	};
	if (!out->open(temporary.string(), spec))
		return fail("cannot create the file");
	if (!out->write_image(format, data, OIIO::AutoStride, ystride))
		return fail("writing the pixels failed");
	if (!out->close())
		return fail("closing the file failed");
	out.reset();
	return commitTemporary(temporary, path);
}

} // namespace timeslice::core::internal
