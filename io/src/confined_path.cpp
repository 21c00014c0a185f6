#include "reloc/io/confined_path.hpp"

#include <filesystem>

namespace reloc {

namespace fs = std::filesystem;

std::string confine_to_root(const std::string& root_dir, const std::string& path, std::string& why) {
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(fs::absolute(root_dir), ec);
  if (ec || path.empty()) {
    why = path.empty() ? "empty path" : "model root " + root_dir + ": " + ec.message();
    return {};
  }
  const fs::path real = fs::weakly_canonical(root / path, ec);  // an absolute `path` replaces root
  if (ec) {
    why = "cannot resolve the path: " + ec.message();
    return {};
  }
  const fs::path rel = real.lexically_relative(root);
  if (rel.empty() || rel == "." || *rel.begin() == "..") {
    why = "outside the model root " + root.string() + " (resolves to " + real.string() + ")";
    return {};
  }
  return real.string();
}

}  // namespace reloc
