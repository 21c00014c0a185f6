#pragma once
#include <cstddef>
#include <string>

namespace reloc::detail {
// Throws IoError naming the file unless the PLY header parses and the file can hold the
// elements it declares (binary: the minimum bytes; ascii: two bytes per value), so PCL never
// allocates for a count the file cannot contain.
void validate_ply_file(const std::string& path, std::size_t max_points = 50'000'000);
}  // namespace reloc::detail
