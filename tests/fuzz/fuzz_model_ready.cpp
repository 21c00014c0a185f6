// A ModelReady sample as the server's DataReader gets it: the CDR bytes through the type the
// participant registers, then the model-root confinement the server applies to its path before
// loading anything. Whatever the bytes, nothing may crash, and a path it accepts must resolve
// inside the root: the root holds a symlink to "/" and one to its parent, so following either is
// an escape the check must catch.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

#include <unistd.h>

#include "TrainingPubSubTypes.h"
#include "cdr_sample.hpp"
#include "reloc/io/confined_path.hpp"

namespace fs = std::filesystem;

namespace {

// ROOT/town/ (a scene folder), ROOT/escape -> /, ROOT/up -> .. : made once per process.
const fs::path& model_root() {
  static const fs::path root = [] {
    const fs::path r = fs::temp_directory_path() / ("reloc_fuzz_model_root_" + std::to_string(::getpid()));
    std::error_code ec;
    fs::create_directories(r / "town", ec);
    fs::create_directory_symlink("/", r / "escape", ec);
    fs::create_directory_symlink("..", r / "up", ec);
    return fs::weakly_canonical(r);
  }();
  return root;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  reloc::msg::ModelReady ev;
  if (!reloc::fuzz::deserialize_sample<reloc::msg::ModelReadyPubSubType>(data, size, ev)) return 0;  // dropped

  std::string why;
  const std::string path = reloc::confine_to_root(model_root().string(), ev.path(), why);
  if (path.empty()) {
    if (why.empty()) std::abort();  // a refusal must say why (the server logs it)
    return 0;
  }
  // Accepted: the resolved path lies inside the root, and resolving it again changes nothing (so
  // what the server loads is what was checked).
  const fs::path rel = fs::path(path).lexically_relative(model_root());
  if (rel.empty() || *rel.begin() == ".." || *rel.begin() == ".") std::abort();
  std::error_code ec;
  if (fs::weakly_canonical(path, ec) != fs::path(path) || ec) std::abort();
  return 0;
}
