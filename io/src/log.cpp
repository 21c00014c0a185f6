#include "reloc/io/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <ctime>

namespace reloc {

void setup_logging(const std::string& level, const std::string& name) {
  std::string lvl = level;
  if (lvl.empty()) {
    const char* env = std::getenv("RELOC_LOG_LEVEL");
    lvl = env ? env : "info";
  }
  auto logger = spdlog::stderr_color_mt(name + "_" + std::to_string(reinterpret_cast<uintptr_t>(&lvl)));
  logger->set_pattern("[%H:%M:%S.%e] [" + name + "] [%^%l%$] %v");
  const auto parsed = spdlog::level::from_str(lvl);
  logger->set_level(parsed);
  spdlog::set_default_logger(logger);
  if (parsed == spdlog::level::off && lvl != "off") spdlog::warn("unknown log level '{}', logging off", lvl);
}

std::string utc_now(const char* strftime_format) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, strftime_format, &tm);
  return buf;
}

std::string utc_now_iso() { return utc_now("%Y-%m-%dT%H:%M:%SZ"); }

}  // namespace reloc
