// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/constraints.h"

#include <cmath>
#include <fstream>
#include <string>
#include <system_error>
#include <utility>

#include <yaml-cpp/yaml.h>

namespace timeslice::core {

Constraints Constraints::reversed() const
{
	Constraints out;
	out.regions.reserve(regions.size());
	for (const RegionCorrespondence &r : regions)
		out.regions.push_back({ r.regionInB, r.regionInA });
	return out;
}

namespace {

/// "file:line:column: what", with the 1-based position of a YAML mark.
std::string where(const std::filesystem::path &path, const YAML::Mark &mark)
{
	std::string s = path.string();
	if (!mark.is_null()) {
		// Separate appends: GCC 12 warns falsely (-Wrestrict) on ":" + string.
		s += ':';
		s += std::to_string(mark.line + 1);
		s += ':';
		s += std::to_string(mark.column + 1);
	}
	return s;
}

std::unexpected<Error> invalid(const std::filesystem::path &path, const YAML::Node &node,
                               const std::string &what)
{
	return makeError(ErrorCode::InvalidData, where(path, node.Mark()) + ": " + what);
}

Result<std::vector<cv::Point2f>> readPolygon(const std::filesystem::path &path,
                                             const YAML::Node &region, const std::string &name)
{
	const YAML::Node node = region[name];
	if (!node)
		return invalid(path, region, "region has no polygon '" + name + "'");
	if (!node.IsSequence())
		return invalid(path, node, "'" + name + "' must be a list of [x, y] points");
	if (node.size() < 3)
		return invalid(path, node,
		               "polygon '" + name + "' needs at least 3 points, has " +
		                       std::to_string(node.size()));
	std::vector<cv::Point2f> polygon;
	polygon.reserve(node.size());
	for (const YAML::Node &point : node) {
		if (!point.IsSequence() || point.size() != 2)
			return invalid(path, point, "a point of '" + name + "' must be [x, y]");
		float xy[2];
		for (int k = 0; k < 2; ++k) {
			// as<float>() throws YAML::TypedBadConversion for non-numbers.
			const double v = point[k].as<double>();
			if (!std::isfinite(v) || std::abs(v) > 1e30)
				return invalid(path, point[k],
				               "coordinate of '" + name +
				                       "' is not a finite number");
			xy[k] = static_cast<float>(v);
		}
		polygon.emplace_back(xy[0], xy[1]);
	}
	return polygon;
}

Result<Constraints> parse(const std::filesystem::path &path, const YAML::Node &root)
{
	if (!root.IsMap())
		return invalid(path, root, "expected a map with 'version' and 'regions'");
	const YAML::Node version = root["version"];
	if (!version)
		return invalid(path, root, "missing 'version' (must be 1)");
	if (!version.IsScalar() || version.Scalar() != "1")
		return invalid(path, version,
		               "unsupported version '" +
		                       (version.IsScalar() ? version.Scalar() : std::string("?")) +
		                       "' (must be 1)");
	Constraints out;
	const YAML::Node regions = root["regions"];
	if (!regions || regions.IsNull())
		return out;
	if (!regions.IsSequence())
		return invalid(path, regions, "'regions' must be a list");
	for (const YAML::Node &region : regions) {
		if (!region.IsMap())
			return invalid(path, region, "a region must be a map with 'a' and 'b'");
		auto a = readPolygon(path, region, "a");
		if (!a)
			return std::unexpected(a.error());
		auto b = readPolygon(path, region, "b");
		if (!b)
			return std::unexpected(b.error());
		out.regions.push_back({ std::move(*a), std::move(*b) });
	}
	return out;
}

Result<void> checkPolygon(const std::vector<cv::Point2f> &polygon, std::size_t index,
                          const char *name)
{
	const std::string which = "region " + std::to_string(index) + " '" + name + "'";
	if (polygon.size() < 3)
		return makeError(ErrorCode::InvalidArgument,
		                 "writeConstraints: " + which + " needs at least 3 points");
	for (const cv::Point2f &p : polygon)
		if (!std::isfinite(p.x) || !std::isfinite(p.y))
			return makeError(ErrorCode::InvalidArgument,
			                 "writeConstraints: " + which + " has a non-finite point");
	return {};
}

void emitPolygon(YAML::Emitter &out, const std::vector<cv::Point2f> &polygon)
{
	out << YAML::Flow << YAML::BeginSeq;
	for (const cv::Point2f &p : polygon)
		out << YAML::Flow << YAML::BeginSeq << p.x << p.y << YAML::EndSeq;
	out << YAML::EndSeq;
}

} // namespace

Result<Constraints> readConstraints(const std::filesystem::path &path)
{
	std::error_code ec;
	if (!std::filesystem::is_regular_file(path, ec))
		return makeError(ErrorCode::NotFound, path.string() + ": no such constraints file");
	try {
		const YAML::Node root = YAML::LoadFile(path.string());
		return parse(path, root);
	} catch (const YAML::BadFile &e) {
		return makeError(ErrorCode::IoError, path.string() + ": cannot read: " + e.msg);
	} catch (const YAML::Exception &e) {
		return makeError(ErrorCode::InvalidData, where(path, e.mark) + ": " + e.msg);
	}
}

Result<void> writeConstraints(const std::filesystem::path &path, const Constraints &constraints)
{
	for (std::size_t k = 0; k < constraints.regions.size(); ++k) {
		if (auto r = checkPolygon(constraints.regions[k].regionInA, k, "a"); !r)
			return r;
		if (auto r = checkPolygon(constraints.regions[k].regionInB, k, "b"); !r)
			return r;
	}
	YAML::Emitter out;
	// 9 significant digits make every float read back exactly.
	out.SetFloatPrecision(9);
	out << YAML::BeginMap << YAML::Key << "version" << YAML::Value << 1;
	out << YAML::Key << "regions" << YAML::Value << YAML::BeginSeq;
	for (const RegionCorrespondence &r : constraints.regions) {
		out << YAML::BeginMap;
		out << YAML::Key << "a" << YAML::Value;
		emitPolygon(out, r.regionInA);
		out << YAML::Key << "b" << YAML::Value;
		emitPolygon(out, r.regionInB);
		out << YAML::EndMap;
	}
	out << YAML::EndSeq << YAML::EndMap;
	if (!out.good())
		return makeError(ErrorCode::InvalidArgument,
		                 "writeConstraints: " + path.string() + ": " + out.GetLastError());

	// Write a sibling temporary file and rename it over the target, so that
	// readers never see a half-written file.
	std::filesystem::path tmp = path;
	tmp += ".tmp";
	{
		std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
		if (!file)
			return makeError(ErrorCode::IoError,
			                 tmp.string() + ": cannot open for writing");
		file << out.c_str() << '\n';
		file.flush();
		if (!file) {
			std::error_code ignored;
			std::filesystem::remove(tmp, ignored);
			return makeError(ErrorCode::IoError, tmp.string() + ": write failed");
		}
	}
	std::error_code ec;
	std::filesystem::rename(tmp, path, ec);
	if (ec) {
		std::error_code ignored;
		std::filesystem::remove(tmp, ignored);
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot replace: " + ec.message());
	}
	return {};
}

} // namespace timeslice::core
