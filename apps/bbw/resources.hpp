// Resources of the command line: memory sizes, the machine's available memory, Ctrl-C.
#pragma once

#include <string>

namespace bbw::cli {

// Parses a size such as "512M", "1.5G", "2GiB", "800000" (bytes); K/M/G/T are powers of
// 1024. "0" means no limit. Throws Error on anything else.
double parse_bytes(const std::string& s);

// MemAvailable from /proc/meminfo in bytes, or 0 when it cannot be read (no limit then).
double available_memory();

// Installs a SIGINT/SIGTERM handler that records the request and restores the default
// action, so a first Ctrl-C stops long work cleanly and a second one kills at once.
void install_interrupt_handler();
// True once Ctrl-C (or SIGTERM) has been received.
bool interrupted();

}  // namespace bbw::cli
