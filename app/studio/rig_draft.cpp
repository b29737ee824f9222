// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "rig_draft.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string_view>

namespace timeslice::studio {

namespace {

std::string number(double v)
{
	char text[64];
	std::snprintf(text, sizeof(text), "%.10g", v);
	return text;
}

/// A YAML double-quoted scalar.
std::string quoted(const std::string &s)
{
	std::string out = "\"";
	for (const char c : s) {
		if (c == '"' || c == '\\')
			out += '\\';
		if (c == '\n') {
			out += "\\n";
			continue;
		}
		out += c;
	}
	return out + "\"";
}

/// A value typed into a numeric field: itself when it reads as a number
/// (the parser then checks its range), else quoted, so the parser names
/// the wrong type instead of the text changing the YAML's structure.
std::string numeric(const std::string &typed)
{
	const auto first = typed.find_first_not_of(" \t");
	const auto last = typed.find_last_not_of(" \t");
	if (first == std::string::npos)
		return quoted(typed);
	const char *begin = typed.data() + first;
	const char *end = typed.data() + last + 1;
	if (*begin == '+')
		++begin;
	double value = 0;
	const auto [ptr, ec] = std::from_chars(begin, end, value);
	// Plain decimal numbers only ("inf" and "nan" are words to YAML).
	const bool plain = ec == std::errc {} && ptr == end && std::isfinite(value);
	return plain ? std::string(begin, end) : quoted(typed);
}

bool blank(const std::string &s)
{
	return s.find_first_not_of(" \t") == std::string::npos;
}

} // namespace

RigDraft draftFromRig(const capture::Rig &rig)
{
	RigDraft d;
	d.name = rig.name;
	d.codec = rig.recording.codec;
	d.queueDepth = std::to_string(rig.recording.queueDepth);
	d.minFreeMb = std::to_string(rig.recording.minFreeMb);
	for (const auto &c : rig.cameras) {
		CameraDraft cd;
		cd.id = c.id;
		cd.backend = c.backend;
		cd.device = c.device;
		cd.format = std::string(core::pixelFormatName(c.format));
		cd.width = std::to_string(c.width);
		cd.height = std::to_string(c.height);
		cd.rate = number(c.rate);
		if (c.positionGiven && !c.angleDeg)
			cd.position = number(c.position);
		if (c.exposureUs != 0)
			cd.exposureUs = number(c.exposureUs);
		if (c.gain != 0)
			cd.gain = number(c.gain);
		for (const auto &[key, value] : c.options) {
			if (!cd.options.empty())
				cd.options += ", ";
			cd.options += key + ": " + value;
		}
		d.cameras.push_back(cd);
	}
	return d;
}

DraftYaml draftToYaml(const RigDraft &d)
{
	DraftYaml y;
	int line = 0;
	auto put = [&](const std::string &text, FieldRef field) {
		y.text += text + "\n";
		++line;
		if (!field.field.empty())
			y.lines[line] = field;
	};
	put("# Rig written by timeslice-studio.", {});
	put("version: 1", {});
	put("name: " + quoted(d.name), { -1, "name" });
	put("recording:", {});
	put("  codec: " + quoted(d.codec), { -1, "codec" });
	put("  queue_depth: " + numeric(d.queueDepth), { -1, "queue_depth" });
	put("  min_free_mb: " + numeric(d.minFreeMb), { -1, "min_free_mb" });
	put(d.cameras.empty() ? "cameras: []" : "cameras:", {});
	for (std::size_t i = 0; i < d.cameras.size(); ++i) {
		const CameraDraft &c = d.cameras[i];
		const int k = static_cast<int>(i);
		put("  - id: " + quoted(c.id), { k, "id" });
		put("    backend: " + quoted(c.backend), { k, "backend" });
		if (!blank(c.device))
			put("    device: " + quoted(c.device), { k, "device" });
		put("    format: " + quoted(c.format), { k, "format" });
		put("    size: [" + numeric(c.width) + ", " + numeric(c.height) + "]",
		    { k, "size" });
		put("    rate: " + numeric(c.rate), { k, "rate" });
		if (!blank(c.position))
			put("    position: " + numeric(c.position), { k, "position" });
		if (!blank(c.exposureUs))
			put("    exposure_us: " + numeric(c.exposureUs), { k, "exposure_us" });
		if (!blank(c.gain))
			put("    gain: " + numeric(c.gain), { k, "gain" });
		if (!blank(c.options)) {
			// Options stay on one line; a line break typed into them
			// would otherwise escape the mapping.
			std::string flat = c.options;
			for (char &ch : flat)
				if (ch == '\n' || ch == '\r')
					ch = ' ';
			put("    options: { " + flat + " }", { k, "options" });
		}
	}
	return y;
}

DraftCheck checkDraft(const RigDraft &draft, const std::string &sourceName)
{
	DraftCheck check;
	const DraftYaml yaml = draftToYaml(draft);
	auto rig = capture::parseRig(yaml.text, sourceName);
	if (rig) {
		check.ok = true;
		check.rig = std::move(*rig);
		return check;
	}
	check.message = rig.error().message;
	// "source:line:col: ..." names the line; the line names the field.
	const std::string lead = sourceName + ":";
	if (check.message.starts_with(lead)) {
		int line = 0;
		const char *begin = check.message.data() + lead.size();
		const char *end = check.message.data() + check.message.size();
		if (auto [ptr, ec] = std::from_chars(begin, end, line); ec == std::errc {}) {
			if (const auto it = yaml.lines.find(line); it != yaml.lines.end())
				check.field = it->second;
		}
	}
	// The parser places the recording settings' problems at the "recording:"
	// mapping (the line of its first key); the message names the key.
	if (check.field.camera < 0 && !check.field.field.empty() && check.field.field != "name") {
		const std::string_view rest =
		        std::string_view(check.message)
		                .substr(std::min(check.message.size(),
		                                 check.message.find(": ") + 2));
		for (const char *key : { "queue_depth", "min_free_mb", "codec" })
			if (rest.starts_with(key)) {
				check.field.field = key;
				break;
			}
	}
	return check;
}

} // namespace timeslice::studio
