#pragma once
// Readers that take a path (PCL, text parsers) get the fuzz input through a per-process temp file.
#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <string>

namespace reloc::fuzz {

inline std::string to_temp_file(const uint8_t* data, size_t size, const char* ext) {
  const std::string path = "/tmp/reloc-fuzz-" + std::to_string(::getpid()) + ext;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace reloc::fuzz
