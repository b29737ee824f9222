// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice cameras [--backend B]: the camera backends of this build, the
// devices each one finds, and what they can do.
#include <cstdio>
#include <memory>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "timeslice/capture/source.h"

namespace timeslice::app {

namespace {

std::string capabilityText(const capture::Capabilities &caps)
{
	std::string formats;
	for (auto f : caps.formats) {
		if (!formats.empty())
			formats += ',';
		formats += core::pixelFormatName(f);
	}
	char text[256];
	std::snprintf(text, sizeof(text), "formats %s; size %dx%d..%dx%d; rate %g..%g fps%s%s%s%s",
	              formats.c_str(), caps.minSize.width, caps.minSize.height, caps.maxSize.width,
	              caps.maxSize.height, caps.minRate, caps.maxRate,
	              caps.exposure ? "; exposure" : "", caps.gain ? "; gain" : "",
	              caps.deviceTimestamps ? "; device timestamps" : "",
	              caps.audio ? "; audio" : "");
	return text;
}

} // namespace

Command addCamerasCommand(CLI::App &app)
{
	auto backend = std::make_shared<std::string>();
	CLI::App *cmd = app.add_subcommand(
	        "cameras", "List the camera backends of this build, the devices each finds and "
	                   "their capabilities");
	cmd->add_option("--backend", *backend, "Only this backend (e.g. virtual, file)");
	return { cmd, [backend] {
		        std::vector<std::string> names = capture::backendNames();
		        if (!backend->empty())
			        names = { *backend };
		        int status = 0;
		        for (const auto &name : names) {
			        auto b = capture::createBackend(name);
			        if (!b)
				        return fail(b.error());
			        std::printf("%s\n", name.c_str());
			        auto devices = (*b)->enumerate();
			        if (!devices) {
				        std::printf("  (cannot enumerate: %s)\n",
				                    devices.error().message.c_str());
				        status = 1;
				        continue;
			        }
			        if (devices->empty())
				        std::printf("  (no devices found)\n");
			        for (const auto &d : *devices)
				        std::printf("  %s  %s\n    %s\n", d.device.c_str(),
				                    d.description.c_str(),
				                    capabilityText(d.capabilities).c_str());
		        }
		        return status;
		} };
}

} // namespace timeslice::app
