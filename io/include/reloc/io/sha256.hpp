#pragma once
// Content identity of files (bundles record their backbone's; the shipped backbones list theirs).
#include <string>

namespace reloc {

// SHA-256 of the file's bytes as 64 lowercase hex digits. Throws IoError naming the file when it
// cannot be read.
std::string sha256_file_hex(const std::string& path);

// The first 12 hex digits, for messages ("3f2a9c01b7de").
inline std::string short_hash(const std::string& hex) { return hex.substr(0, 12); }

}  // namespace reloc
