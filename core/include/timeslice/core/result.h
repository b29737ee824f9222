// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <expected>
#include <string>
#include <utility>

namespace timeslice::core {

/// \brief Category of an expected failure; the message says what and where.
enum class ErrorCode {
	InvalidArgument, ///< A caller-supplied value is out of range or inconsistent.
	NotFound, ///< A file or device does not exist.
	IoError, ///< Reading or writing failed part-way.
	InvalidData, ///< A file exists but its content is not what it claims to be.
	Unsupported, ///< The request is valid but this build cannot do it.
	Cancelled, ///< The caller asked to stop.
	Busy, ///< Another process holds what is asked for (a take being recorded).
};

/// \brief An expected failure: a code plus a message for the user that names
/// the file, device or option concerned.
struct Error {
	ErrorCode code = ErrorCode::InvalidArgument;
	std::string message;
};

/// \brief Value-or-error return type used across every module API.
template <typename T> using Result = std::expected<T, Error>;

/// \brief Shorthand to build an unexpected Error.
inline std::unexpected<Error> makeError(ErrorCode code, std::string message)
{
	return std::unexpected<Error>(Error { code, std::move(message) });
}

/// \brief Outcome of an options struct's validate().
enum class Validity {
	Valid, ///< Every value is usable as given.
	Adjusted, ///< Some values were clamped into range; see the message.
	Invalid, ///< At least one value cannot be used; see the message.
};

/// \brief Result of validating an options struct.
struct Validation {
	Validity validity = Validity::Valid;
	std::string message; ///< Empty when Valid; otherwise names each offending field.

	bool ok() const { return validity != Validity::Invalid; }
};

} // namespace timeslice::core
