#pragma once
#include <cstddef>
#include <string>

namespace reloc::detail {
// Throws IoError naming the file unless the PCD header is self-consistent and the data it
// declares is present (binary: enough bytes; ascii: enough rows).
void validate_pcd_file(const std::string& path, std::size_t max_points = 50'000'000);
}  // namespace reloc::detail
