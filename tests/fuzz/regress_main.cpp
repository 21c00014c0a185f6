// Replays every file under the given directories through LLVMFuzzerTestOneInput (gcc builds).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  int n = 0;
  for (int a = 1; a < argc; ++a) {
    if (!std::filesystem::is_directory(argv[a])) continue;
    for (const auto& e : std::filesystem::recursive_directory_iterator(argv[a])) {
      if (!e.is_regular_file()) continue;
      std::ifstream f(e.path(), std::ios::binary);
      std::vector<uint8_t> b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      LLVMFuzzerTestOneInput(b.data(), b.size());
      ++n;
    }
  }
  // Plus a few structural edge cases every decoder must survive.
  const std::vector<std::vector<uint8_t>> edge = {
      {}, {0}, std::vector<uint8_t>(7, 0xff), std::vector<uint8_t>(4096, 0)};
  for (const auto& b : edge) LLVMFuzzerTestOneInput(b.data(), b.size());
  std::printf("replayed %d corpus files + %zu edge cases\n", n, edge.size());
  return 0;
}
