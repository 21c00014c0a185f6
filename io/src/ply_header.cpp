// PCL's PLYReader resizes its buffer to the header's vertex count before reading any data, so a
// one-line lie ("element vertex 999999993") costs gigabytes. Outside PLY files are checked here
// first; PCL still does the actual parsing.
#include <fstream>
#include <sstream>
#include <vector>

#include "ply_header.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/io/text_parse.hpp"

namespace reloc::detail {
namespace {

struct Element {
  std::string name;
  long count = 0;
  long min_bytes = 0;  // binary: fixed properties + one count byte per list
  long min_values = 0;  // ascii: one value per property (a list needs at least its count)
};

long type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

}  // namespace

void validate_ply_file(const std::string& path, std::size_t max_points) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError(path, 0, "cannot open file");
  std::string l;
  long line = 0;
  auto next = [&]() {
    if (!std::getline(f, l)) return false;
    ++line;
    if (!l.empty() && l.back() == '\r') l.pop_back();
    return true;
  };
  if (!next() || l != "ply") throw IoError(path, 1, "not a PLY file (first line is not 'ply')");
  std::string format;
  std::vector<Element> elements;
  bool ended = false;
  while (!ended && next()) {
    std::istringstream ss(l);
    std::string key;
    ss >> key;
    if (key.empty() || key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      ss >> format;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        throw IoError(path, line, "PLY header: unknown format '" + format + "'");
    } else if (key == "element") {
      Element e;
      std::string count;
      ss >> e.name >> count;
      e.count = parse_long(count, path, line, "a PLY element count", 0);
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) throw IoError(path, line, "PLY header: property before any element");
      std::string type;
      ss >> type;
      auto& e = elements.back();
      if (type == "list") {
        std::string count_type, item_type;
        ss >> count_type >> item_type;
        if (type_size(count_type) == 0 || type_size(item_type) == 0)
          throw IoError(path, line, "PLY header: bad list types in '" + l + "'");
        e.min_bytes += type_size(count_type);
      } else {
        if (type_size(type) == 0) throw IoError(path, line, "PLY header: unknown property type '" + type + "'");
        e.min_bytes += type_size(type);
      }
      ++e.min_values;
    } else if (key == "end_header") {
      ended = true;
    } else {
      throw IoError(path, line, "unexpected PLY header line '" + l + "'");
    }
  }
  if (!ended) throw IoError(path, line, "PLY header has no end_header");
  if (format.empty()) throw IoError(path, 0, "PLY header has no format line");
  const auto start = f.tellg();
  f.seekg(0, std::ios::end);
  // An ascii file may end without its last newline.
  const long avail = static_cast<long>(f.tellg() - start) + (format == "ascii" ? 1 : 0);
  long need = 0;
  for (const auto& e : elements) {
    if (static_cast<std::size_t>(e.count) > max_points)
      throw IoError(path, 0,
                    "PLY declares " + std::to_string(e.count) + " '" + e.name + "' elements, more than the limit");
    // PCL walks every element even without properties: a huge empty element is a hang.
    if (e.count > 0 && e.min_values == 0)
      throw IoError(path, 0, "PLY element '" + e.name + "' has a count but no properties");
    // Each value takes its bytes (binary) or at least a digit and a separator (ascii).
    const long per = format == "ascii" ? 2 * e.min_values : e.min_bytes;
    if (per > 0 && e.count > (avail - need) / per)
      throw IoError(path, 0,
                    "PLY data truncated: " + std::to_string(avail) + " bytes cannot hold " + std::to_string(e.count) +
                        " '" + e.name + "' elements");
    need += e.count * per;
  }
}

}  // namespace reloc::detail
