#include "fuzz_file.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/io/results_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = reloc::fuzz::to_temp_file(data, size, ".csv");
  try {
    reloc::read_results_csv(path);
  } catch (const reloc::IoError&) {
  }
  return 0;
}
