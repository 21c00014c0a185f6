#include "reloc/io/cloud_io.hpp"
#include "reloc/io/io_error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    reloc::decode_oxford_bin(data, size, "fuzz");
  } catch (const reloc::IoError&) {
  }
  return 0;
}
