// PCL's PCDReader trusts the header (a short SIZE/TYPE list or an overstated POINTS count can
// crash it), so outside PCD files are checked here first; PCL still does the actual parsing.
#include <algorithm>
#include <fstream>
#include <sstream>
#include <vector>

#include "pcd_header.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/io/text_parse.hpp"

namespace reloc::detail {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::istringstream ss(line);
  std::vector<std::string> out;
  std::string t;
  while (ss >> t) out.push_back(t);
  return out;
}

}  // namespace

void validate_pcd_file(const std::string& path, std::size_t max_points) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError(path, 0, "cannot open file");
  std::vector<std::string> fields, sizes, types, counts;
  long width = -1, height = -1, points = -1, line = 0;
  std::string data, l;
  while (std::getline(f, l)) {
    ++line;
    if (!l.empty() && l.back() == '\r') l.pop_back();
    // PCL splits header lines differently around control bytes; a real header has none.
    for (const char ch : l)
      if (static_cast<unsigned char>(ch) < 0x20 && ch != '\t')
        throw IoError(path, line, "PCD header line has a control byte");
    if (l.empty() || l[0] == '#') continue;
    auto tok = split(l);
    if (tok.empty()) continue;
    const std::string key = tok[0];
    tok.erase(tok.begin());
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS")
      fields = tok;
    else if (key == "SIZE")
      sizes = tok;
    else if (key == "TYPE")
      types = tok;
    else if (key == "COUNT")
      counts = tok;
    else if (key == "WIDTH" && tok.size() == 1)
      width = parse_long(tok[0], path, line, "a PCD header count", 0);
    else if (key == "HEIGHT" && tok.size() == 1)
      height = parse_long(tok[0], path, line, "a PCD header count", 0);
    else if (key == "POINTS" && tok.size() == 1)
      points = parse_long(tok[0], path, line, "a PCD header count", 0);
    else if (key == "DATA" && tok.size() == 1) {
      data = tok[0];
      break;
    } else
      throw IoError(path, line, "unexpected PCD header line '" + l + "'");
  }
  if (data.empty()) throw IoError(path, line, "not a PCD file (no DATA line)");
  if (fields.empty()) throw IoError(path, 0, "PCD header has no FIELDS");
  if (counts.empty()) counts.assign(fields.size(), "1");
  if (sizes.size() != fields.size() || types.size() != fields.size() || counts.size() != fields.size())
    throw IoError(path, 0, "PCD header: FIELDS, SIZE, TYPE and COUNT have different lengths");
  long step = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const long sz = parse_long(sizes[i], path, 0, "a PCD field SIZE", 0),
               cnt = parse_long(counts[i], path, 0, "a PCD field COUNT", 0);
    if (sz != 1 && sz != 2 && sz != 4 && sz != 8) throw IoError(path, 0, "PCD header: bad SIZE " + sizes[i]);
    if (types[i] != "F" && types[i] != "I" && types[i] != "U")
      throw IoError(path, 0, "PCD header: bad TYPE " + types[i]);
    // PCL has no 1- or 2-byte float: it would take the field as unknown and mis-size the point.
    if (types[i] == "F" && sz != 4 && sz != 8) throw IoError(path, 0, "PCD header: a float field of SIZE " + sizes[i]);
    if (cnt < 1 || cnt > 4096) throw IoError(path, 0, "PCD header: bad COUNT " + counts[i]);
    step += sz * cnt;
  }
  if (height < 0) height = 1;
  if (width < 0 || points < 0) throw IoError(path, 0, "PCD header needs WIDTH and POINTS");
  if (width * height != points)
    throw IoError(path, 0,
                  "PCD header: WIDTH x HEIGHT (" + std::to_string(width * height) + ") != POINTS (" +
                      std::to_string(points) + ")");
  if (static_cast<std::size_t>(points) > max_points)
    throw IoError(path, 0, "PCD declares " + std::to_string(points) + " points, more than the limit");
  if (data == "binary") {
    const auto start = f.tellg();
    f.seekg(0, std::ios::end);
    const long avail = static_cast<long>(f.tellg() - start);
    if (avail < points * step)
      throw IoError(path, 0,
                    "PCD binary data truncated: " + std::to_string(avail) + " bytes for " + std::to_string(points) +
                        " points of " + std::to_string(step) + " bytes");
  } else if (data == "ascii") {
    long rows = 0;
    while (std::getline(f, l) && rows < points)
      if (l.find_first_not_of(" \t\r") != std::string::npos) {
        if (static_cast<long>(split(l).size()) < static_cast<long>(fields.size()))
          throw IoError(path, line + rows + 1, "PCD ascii row has fewer values than FIELDS");
        ++rows;
      }
    if (rows < points)
      throw IoError(path, 0,
                    "PCD ascii data has " + std::to_string(rows) + " rows, header says " + std::to_string(points));
  } else if (data != "binary_compressed") {
    throw IoError(path, 0, "PCD header: unknown DATA '" + data + "'");
  }
}

}  // namespace reloc::detail
