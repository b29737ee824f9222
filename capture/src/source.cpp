// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/capture/source.h"

#include <charconv>
#include <ctime>
#include <span>

namespace timeslice::capture {

namespace internal {
/// The backends this build compiled, in order (generated: builtin_backends.cpp).
std::span<const BackendEntry> builtinBackends();
} // namespace internal

std::string SourceLocation::prefix() const
{
	if (file.empty() && line == 0)
		return {};
	if (line == 0)
		return file + ": ";
	return file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
}

const SourceLocation &CameraConfig::locate(std::string_view field) const
{
	const auto it = fieldWhere.find(std::string(field));
	return it != fieldWhere.end() ? it->second : where;
}

Result<double> CameraConfig::numberOption(const std::string &key, double fallback) const
{
	const auto it = options.find(key);
	if (it == options.end())
		return fallback;
	const std::string &text = it->second;
	double value = 0;
	const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
	if (ec != std::errc() || end != text.data() + text.size())
		return core::makeError(ErrorCode::InvalidArgument,
		                       locate("options." + key).prefix() + "camera '" + id +
		                               "': option " + key + " = '" + text +
		                               "' is not a number");
	return value;
}

std::vector<std::string> backendNames()
{
	std::vector<std::string> names;
	for (const auto &entry : internal::builtinBackends())
		names.emplace_back(entry.name);
	return names;
}

Result<std::unique_ptr<Backend>> createBackend(std::string_view name)
{
	std::string known;
	for (const auto &entry : internal::builtinBackends()) {
		if (name == entry.name)
			return entry.create();
		known += (known.empty() ? "" : ", ") + std::string(entry.name);
	}
	return core::makeError(ErrorCode::NotFound, "unknown camera backend '" + std::string(name) +
	                                                    "' (this build has: " + known + ")");
}

Result<std::unique_ptr<Source>> openSource(const CameraConfig &config)
{
	for (const auto &entry : internal::builtinBackends()) {
		auto backend = entry.create();
		if (backend->match(config))
			return backend->open(config);
	}
	auto missing = createBackend(config.backend);
	return std::unexpected(
	        Error { ErrorCode::NotFound, config.locate("backend").prefix() + "camera '" +
	                                             config.id + "': " + missing.error().message });
}

std::int64_t hostNowNs()
{
	timespec ts {};
	::clock_gettime(CLOCK_MONOTONIC, &ts);
	return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

} // namespace timeslice::capture
