#include "fuzz_file.hpp"
#include "reloc/io/dataset.hpp"
#include "reloc/io/io_error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = reloc::fuzz::to_temp_file(data, size, ".txt");
  try {
    reloc::read_kitti_poses(path);
  } catch (const reloc::IoError&) {
  }
  try {
    reloc::read_times(path);
  } catch (const reloc::IoError&) {
  }
  return 0;
}
