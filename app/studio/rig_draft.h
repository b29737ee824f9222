// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// A rig as the editor holds it: every value as typed, turned into rig YAML
// for the rig parser (which alone decides what is valid), with the line of
// each value so that a parser message lands on the field it names.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "timeslice/capture/rig.h"

namespace timeslice::studio {

/// \brief One camera of a draft: the values of its form, as typed.
struct CameraDraft {
	std::string id;
	std::string backend = "virtual";
	std::string device;
	std::string format = "bgr8";
	std::string width = "640";
	std::string height = "480";
	std::string rate = "30";
	std::string position;
	std::string exposureUs;
	std::string gain;
	std::string options; ///< "key: value, key: value" (a YAML flow mapping's inside).
};

/// \brief A rig's form: its recording settings and cameras, as typed.
struct RigDraft {
	std::string name = "rig";
	std::string codec = "raw";
	std::string queueDepth = "16";
	std::string minFreeMb = "512";
	std::vector<CameraDraft> cameras;
};

/// \brief Where a field's value is: camera index (-1: the rig) and field name
/// ("name", "codec", "queue_depth", "min_free_mb", "id", "backend", "device",
/// "format", "size", "rate", "position", "exposure_us", "gain", "options").
struct FieldRef {
	int camera = -1;
	std::string field;
	bool operator==(const FieldRef &) const = default;
};

/// \brief Rig YAML written from a draft, and the field of each line.
struct DraftYaml {
	std::string text;
	std::map<int, FieldRef> lines; ///< 1-based line -> field.
};

/// \brief The draft of a parsed rig (its cameras' values as given or defaulted).
RigDraft draftFromRig(const capture::Rig &rig);

/// \brief Writes \p draft as rig YAML, one value per line.
DraftYaml draftToYaml(const RigDraft &draft);

/// \brief What checking a draft gives: the parsed rig, or the parser's
/// message and the field it names.
struct DraftCheck {
	bool ok = false;
	capture::Rig rig; ///< Valid when ok.
	std::string message; ///< The parser's message (its "file:line:col: " prefix kept).
	FieldRef field; ///< The field the message names; camera -1 and field "" if none.
};

/// \brief Parses draftToYaml(\p draft) with the rig parser; \p sourceName
/// names the text in messages (the rig file, when there is one).
DraftCheck checkDraft(const RigDraft &draft, const std::string &sourceName);

} // namespace timeslice::studio
