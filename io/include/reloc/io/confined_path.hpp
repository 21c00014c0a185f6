#pragma once
// Paths that arrive from outside (a ModelReady sample over DDS) confined to one directory.
#include <string>

namespace reloc {

// `path` (relative to `root`, or absolute) resolved with every symlink that exists followed; the
// result when it lies inside `root` (itself resolved), else "" with the reason in `why`. Load what
// it returns, not `path`: a symlink swapped in later is then not followed again.
std::string confine_to_root(const std::string& root, const std::string& path, std::string& why);

}  // namespace reloc
