#include <string>

#include "reloc/io/config.hpp"
#include "reloc/io/io_error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto j = reloc::parse_json_text(text, "fuzz.json");
    reloc::reject_unknown_keys(j, {"epochs", "batch", "lr_max"}, "fuzz");
    int epochs = 0;
    reloc::get_if_present(j, "epochs", epochs, "fuzz");
  } catch (const reloc::IoError&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
