// A training job's config as a job file or the trainer service's config_json carries it: whatever
// is accepted must validate and read back the same; everything else is refused with
// std::invalid_argument (or IoError for bad JSON), never a crash or a silent conversion.
#include <cstdlib>
#include <string>

#include "reloc/io/config.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/trainer/job_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using reloc::trainer::JobConfig;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const JobConfig c = JobConfig::from_json(reloc::parse_json_text(text, "fuzz.json"), "fuzz.json");
    if (!c.validate().empty()) std::abort();
    if (JobConfig::from_json(c.to_json()).to_json() != c.to_json()) std::abort();
  } catch (const reloc::IoError&) {
  } catch (const std::invalid_argument&) {
  }
  // The same bytes as a --set override over the defaults.
  try {
    nlohmann::json overrides = nlohmann::json::object();
    reloc::trainer::apply_override(overrides, text);
    reloc::trainer::resolve_config("cpu", "", overrides);
  } catch (const reloc::IoError&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
