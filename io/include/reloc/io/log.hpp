#pragma once
#include <string>

namespace reloc {

// One logging set-up for every executable: level from the argument if non-empty, else from
// RELOC_LOG_LEVEL, else "info". Logs go to stderr so stdout stays for results and progress.
void setup_logging(const std::string& level = "", const std::string& name = "reloc");

// Now in UTC as ISO 8601, "2026-12-21T13:20:00Z": the date written into manifests and reports.
std::string utc_now_iso();
// The current UTC time in a strftime format (e.g. "%Y%m%dT%H%M%SZ" for version strings).
std::string utc_now(const char* strftime_format);

}  // namespace reloc
