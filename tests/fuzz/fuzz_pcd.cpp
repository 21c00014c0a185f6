#include "fuzz_file.hpp"
#include "reloc/io/cloud_io.hpp"
#include "reloc/io/io_error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = reloc::fuzz::to_temp_file(data, size, ".pcd");
  try {
    reloc::read_pcd(path);
  } catch (const reloc::IoError&) {
  }
  return 0;
}
