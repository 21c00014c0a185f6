#include "reloc/models/bundle.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto f = reloc::models::decode_safetensors(data, size, "fuzz.safetensors");
    reloc::models::manifest_of(f, "fuzz.safetensors");
  } catch (const reloc::BundleError&) {
  }
  return 0;
}
