#include "reloc/models/bundle.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>

namespace reloc::models {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxHeader = 64u << 20;  // the reference implementation uses 100 MB
constexpr int kMaxJsonDepth = 32;

[[noreturn]] void fail(const std::string& name, const std::string& what) { throw BundleError(name + ": " + what); }

std::string shape_str(const std::vector<int64_t>& s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

bool parse_dtype(const std::string& s, DType& t) {
  static const std::array<std::pair<const char*, DType>, 5> k = {
      {{"F32", DType::kF32}, {"F64", DType::kF64}, {"I32", DType::kI32}, {"I64", DType::kI64}, {"U8", DType::kU8}}};
  for (const auto& [n, v] : k)
    if (s == n) {
      t = v;
      return true;
    }
  return false;
}

// Rejects absurd nesting before the DOM parser sees it (bounded memory and stack on fuzz input).
bool depth_ok(const char* p, std::size_t n) {
  int depth = 0;
  bool in_str = false;
  for (std::size_t i = 0; i < n; ++i) {
    const char c = p[i];
    if (in_str) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_str = false;
    } else if (c == '"') {
      in_str = true;
    } else if (c == '{' || c == '[') {
      if (++depth > kMaxJsonDepth) return false;
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return true;
}

std::vector<uint8_t> read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BundleError(path + ": cannot open");
  in.seekg(0, std::ios::end);
  const std::streamoff n = in.tellg();
  if (n < 0) throw BundleError(path + ": cannot read size");
  in.seekg(0);
  std::vector<uint8_t> buf(static_cast<std::size_t>(n));
  if (n > 0 && !in.read(reinterpret_cast<char*>(buf.data()), n)) throw BundleError(path + ": read failed");
  return buf;
}

}  // namespace

const char* dtype_name(DType t) {
  switch (t) {
    case DType::kF32: return "F32";
    case DType::kF64: return "F64";
    case DType::kI32: return "I32";
    case DType::kI64: return "I64";
    case DType::kU8: return "U8";
  }
  return "?";
}

std::size_t dtype_size(DType t) {
  switch (t) {
    case DType::kF32:
    case DType::kI32: return 4;
    case DType::kF64:
    case DType::kI64: return 8;
    case DType::kU8: return 1;
  }
  return 1;
}

std::size_t TensorEntry::numel() const {
  std::size_t n = 1;
  for (int64_t s : shape) n *= static_cast<std::size_t>(s);
  return n;
}

SafetensorsFile decode_safetensors(const uint8_t* bytes, std::size_t size, const std::string& name) {
  if (size < 8) fail(name, "truncated: " + std::to_string(size) + " bytes, need at least 8");
  uint64_t hlen = 0;
  for (int i = 7; i >= 0; --i) hlen = (hlen << 8) | bytes[i];
  if (hlen > kMaxHeader) fail(name, "header length " + std::to_string(hlen) + " exceeds the limit");
  if (hlen > size - 8)
    fail(name, "truncated: header length " + std::to_string(hlen) + " but only " + std::to_string(size - 8) +
                   " bytes follow");
  const char* hp = reinterpret_cast<const char*>(bytes + 8);
  if (!depth_ok(hp, hlen)) fail(name, "header JSON nested too deeply");
  json h = json::parse(hp, hp + hlen, nullptr, /*allow_exceptions=*/false);
  if (h.is_discarded()) fail(name, "header is not valid JSON");
  if (!h.is_object()) fail(name, "header JSON is not an object");

  SafetensorsFile f;
  const std::size_t data_size = size - 8 - hlen;
  std::vector<std::pair<std::size_t, std::size_t>> ranges;
  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string& key = it.key();
    const json& v = it.value();
    if (key == "__metadata__") {
      if (!v.is_object()) fail(name, "__metadata__ is not an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) fail(name, "__metadata__['" + m.key() + "'] is not a string");
        f.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor '" + key + "': ";
    if (!v.is_object()) fail(name, where + "entry is not an object");
    const auto dt = v.find("dtype");
    const auto sh = v.find("shape");
    const auto of = v.find("data_offsets");
    if (dt == v.end() || !dt->is_string()) fail(name, where + "missing string 'dtype'");
    if (sh == v.end() || !sh->is_array()) fail(name, where + "missing array 'shape'");
    if (of == v.end() || !of->is_array() || of->size() != 2) fail(name, where + "'data_offsets' must be [begin, end]");
    TensorEntry e;
    if (!parse_dtype(dt->get<std::string>(), e.dtype))
      fail(name, where + "unsupported dtype '" + dt->get<std::string>() + "'");
    if (sh->size() > 8) fail(name, where + "more than 8 dimensions");
    std::size_t numel = 1;
    for (const json& s : *sh) {
      if (!s.is_number_unsigned()) fail(name, where + "shape entries must be non-negative integers");
      const uint64_t d = s.get<uint64_t>();
      if (d > data_size || (d != 0 && numel > data_size / d)) fail(name, where + "shape larger than the file");
      numel *= static_cast<std::size_t>(d);
      e.shape.push_back(static_cast<int64_t>(d));
    }
    if (!(*of)[0].is_number_unsigned() || !(*of)[1].is_number_unsigned())
      fail(name, where + "data_offsets must be non-negative integers");
    const uint64_t b = (*of)[0].get<uint64_t>(), en = (*of)[1].get<uint64_t>();
    if (b > en || en > data_size)
      fail(name, where + "data_offsets [" + std::to_string(b) + ", " + std::to_string(en) + "] outside the " +
                     std::to_string(data_size) + "-byte data section (truncated?)");
    if (en - b != numel * dtype_size(e.dtype))
      fail(name, where + "shape " + shape_str(e.shape) + " x " + dtype_name(e.dtype) + " needs " +
                     std::to_string(numel * dtype_size(e.dtype)) + " bytes, data_offsets give " +
                     std::to_string(en - b));
    e.begin = b;
    e.end = en;
    ranges.emplace_back(b, en);
    f.tensors.emplace(key, std::move(e));
  }
  std::sort(ranges.begin(), ranges.end());
  for (std::size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].first < ranges[i - 1].second) fail(name, "tensor data ranges overlap");
  f.data.assign(bytes + 8 + hlen, bytes + size);
  return f;
}

std::vector<uint8_t> encode_safetensors(const SafetensorsFile& f) {
  json h = json::object();
  if (!f.metadata.empty()) h["__metadata__"] = f.metadata;
  std::size_t off = 0;
  for (const auto& [k, e] : f.tensors) {
    const std::size_t n = e.end - e.begin;
    h[k] = {{"dtype", dtype_name(e.dtype)}, {"shape", e.shape}, {"data_offsets", {off, off + n}}};
    off += n;
  }
  std::string hs = h.dump();
  while (hs.size() % 8) hs.push_back(' ');  // align the data section (allowed by the format)
  std::vector<uint8_t> out(8 + hs.size() + off);
  uint64_t hl = hs.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(hl >> (8 * i));
  std::memcpy(out.data() + 8, hs.data(), hs.size());
  std::size_t pos = 8 + hs.size();
  for (const auto& [k, e] : f.tensors) {
    if (e.end > f.data.size() || e.begin > e.end) throw BundleError("encode: tensor '" + k + "' out of range");
    std::memcpy(out.data() + pos, f.data.data() + e.begin, e.end - e.begin);
    pos += e.end - e.begin;
  }
  return out;
}

SafetensorsFile read_safetensors(const std::string& path) {
  const std::vector<uint8_t> buf = read_all(path);
  return decode_safetensors(buf.data(), buf.size(), path);
}

void write_safetensors(const std::string& path, const SafetensorsFile& f) {
  const std::vector<uint8_t> buf = encode_safetensors(f);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw BundleError(path + ": cannot open for writing");
    out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
    if (!out) throw BundleError(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw BundleError(path + ": rename failed");
}

uint32_t crc32(const uint8_t* data, std::size_t size) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::string checksum_string(const std::vector<uint8_t>& data) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "crc32:%08x", crc32(data.data(), data.size()));
  return buf;
}

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// A manifest value for an error message, cut short (hostile manifests can hold anything).
std::string shown(const json& v) {
  const std::string s = v.dump();
  return s.size() > 40 ? s.substr(0, 40) + "..." : s;
}

constexpr const char* kSolverKeys[] = {"sc2pcr_d_thre", "sc2pcr_inlier_threshold", "ransac_inlier_threshold"};

double* solver_field(SolverThresholds& t, const std::string& key) {
  if (key == kSolverKeys[0]) return &t.sc2pcr_d_thre;
  if (key == kSolverKeys[1]) return &t.sc2pcr_inlier_threshold;
  if (key == kSolverKeys[2]) return &t.ransac_inlier_threshold;
  return nullptr;
}

// Unset (0) thresholds are omitted: a manifest without per-scene thresholds has no "solver" key.
json solver_to_json(SolverThresholds t) {
  json j = json::object();
  for (const char* k : kSolverKeys)
    if (const double v = *solver_field(t, k); v != 0) j[k] = v;
  return j;
}

SolverThresholds solver_from_json(const json& j, const std::string& file) {
  if (!j.is_object()) throw BundleError(file + ": manifest field 'solver' must be an object");
  SolverThresholds t;
  for (auto it = j.begin(); it != j.end(); ++it) {
    double* dst = solver_field(t, it.key());
    const std::string name = "'solver." + it.key().substr(0, 40) + "'";
    if (!dst) throw BundleError(file + ": unknown manifest field " + name);
    const double v = it->is_number() ? it->get<double>() : std::numeric_limits<double>::quiet_NaN();
    if (!(v >= kMinSolverThreshold && v <= kMaxSolverThreshold))
      throw BundleError(file + ": manifest field " + name + " must be a number in [" + num(kMinSolverThreshold) + ", " +
                        num(kMaxSolverThreshold) + "] m, got " + shown(*it));
    *dst = v;
  }
  return t;
}

bool is_sha256_hex(const json& v) {
  if (!v.is_string()) return false;
  const std::string& s = v.get_ref<const std::string&>();
  return s.size() == 64 &&
         std::all_of(s.begin(), s.end(), [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

// A gate field for an error message: "<file>: gate field 'min_inliers' must be ..., got ...".
[[noreturn]] void gate_fail(const std::string& file, const std::string& key, const std::string& rule, const json& v) {
  throw BundleError(file + ": gate field '" + key.substr(0, 40) + "' must be " + rule + ", got " + shown(v));
}

double gate_number(const json& j, const std::string& file, const char* key, double lo, double hi, bool open_lo) {
  const auto it = j.find(key);
  if (it == j.end()) throw BundleError(file + ": gate field '" + key + "' missing");
  const double v = it->is_number() ? it->get<double>() : std::numeric_limits<double>::quiet_NaN();
  const bool ok = (open_lo ? v > lo : v >= lo) && v <= hi;
  if (!ok)
    gate_fail(file, key, std::string("a number in ") + (open_lo ? "(" : "[") + num(lo) + ", " + num(hi) + "]", *it);
  return v;
}

}  // namespace

json ConfidenceGate::to_json() const {
  json j{{"min_inliers", min_inliers},
         {"min_inlier_ratio", min_inlier_ratio},
         {"target_precision", target_precision},
         {"precision", precision},
         {"coverage", coverage},
         {"date", date}};
  if (!sequences.empty()) j["sequences"] = sequences;
  return j;
}

ConfidenceGate ConfidenceGate::from_json(const json& j, const std::string& file) {
  if (!j.is_object()) throw BundleError(file + ": gate must be a JSON object, got " + shown(j));
  static const char* const kKeys[] = {"min_inliers", "min_inlier_ratio", "target_precision", "precision", "coverage",
                                      "date",        "sequences"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find_if(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return it.key() == k; }) ==
        std::end(kKeys))
      throw BundleError(file + ": unknown gate field '" + it.key().substr(0, 40) + "'");
  ConfidenceGate g;
  {
    const auto it = j.find("min_inliers");
    if (it == j.end()) throw BundleError(file + ": gate field 'min_inliers' missing");
    const std::string rule = "an integer in [0, " + std::to_string(kMaxGateInliers) + "]";
    if (!it->is_number_integer()) gate_fail(file, "min_inliers", rule, *it);
    const long long v = it->get<long long>();
    if (v < 0 || v > kMaxGateInliers) gate_fail(file, "min_inliers", rule, *it);
    g.min_inliers = static_cast<int>(v);
  }
  g.min_inlier_ratio = gate_number(j, file, "min_inlier_ratio", 0.0, 1.0, false);
  g.target_precision = gate_number(j, file, "target_precision", 0.0, 1.0, true);
  g.precision = gate_number(j, file, "precision", 0.0, 1.0, false);
  g.coverage = gate_number(j, file, "coverage", 0.0, 1.0, false);
  {
    const auto it = j.find("date");
    if (it == j.end()) throw BundleError(file + ": gate field 'date' missing");
    if (!it->is_string() || it->get_ref<const std::string&>().size() > 64)
      gate_fail(file, "date", "a string of at most 64 characters", *it);
    g.date = it->get<std::string>();
  }
  if (const auto it = j.find("sequences"); it != j.end()) {
    if (!it->is_array() || it->size() > 10000) gate_fail(file, "sequences", "an array of sequence names", *it);
    for (const auto& q : *it) {
      if (!q.is_string() || q.get_ref<const std::string&>().size() > 256)
        gate_fail(file, "sequences", "an array of sequence names", q);
      g.sequences.push_back(q.get<std::string>());
    }
  }
  return g;
}

bool ConfidenceGate::operator==(const ConfidenceGate& o) const {
  return min_inliers == o.min_inliers && min_inlier_ratio == o.min_inlier_ratio &&
         target_precision == o.target_precision && precision == o.precision && coverage == o.coverage &&
         date == o.date && sequences == o.sequences;
}

ConfidenceGate gate_from_calibration(const json& c, const std::string& file) {
  if (!c.is_object()) throw BundleError(file + ": not a calibration (a JSON object from `reloc_eval calibrate-gate`)");
  const auto reachable = c.find("reachable");
  const auto gate = c.find("gate");
  if (reachable == c.end() || gate == c.end())
    throw BundleError(file + ": not a `reloc_eval calibrate-gate` output (no 'reachable' / 'gate')");
  if (!reachable->is_boolean() || !reachable->get<bool>() || gate->is_null()) {
    const auto msg = c.find("message");
    throw BundleError(file + ": the calibration found no gate reaching its precision target" +
                      (msg != c.end() && msg->is_string() ? " (" + msg->get<std::string>() + ")" : std::string()) +
                      "; nothing to set");
  }
  if (!gate->is_object()) throw BundleError(file + ": 'gate' must be an object, got " + shown(*gate));
  // The manifest's form, checked by the manifest's own rules.
  json g = json::object();
  for (const char* k : {"min_inliers", "min_inlier_ratio"})
    if (const auto it = gate->find(k); it != gate->end()) g[k] = *it;
  for (const char* k : {"target_precision", "precision", "coverage", "date", "sequences"})
    if (const auto it = c.find(k); it != c.end()) g[k] = *it;
  return ConfidenceGate::from_json(g, file);
}

json BundleManifest::to_json() const {
  json j{{"format_version", format_version},
         {"kind", kind},
         {"scene", scene},
         {"version", version},
         {"profile", profile.to_json()},
         {"global_head", global_head},
         {"lfe", lfe},
         {"num_clusters", num_clusters},
         {"coord_mean", {coord_mean.x(), coord_mean.y(), coord_mean.z()}},
         {"training", training},
         {"checksum", checksum}};
  if (voxel_size != 0.f) j["voxel_size"] = voxel_size;  // 0 = a scene's "the backbone's"
  if (!solver.empty()) j["solver"] = solver_to_json(solver);
  if (!backbone_sha256.empty()) j["backbone_sha256"] = backbone_sha256;  // absent = not recorded
  if (gate) j["gate"] = gate->to_json();  // absent = no calibrated gate
  return j;
}

BundleManifest BundleManifest::from_json(const json& j, const std::string& file) {
  if (!j.is_object()) throw BundleError(file + ": manifest is not a JSON object");
  BundleManifest m;
  auto field = [&](const char* key) -> const json& {
    auto it = j.find(key);
    if (it == j.end()) throw BundleError(file + ": manifest field '" + key + "' missing");
    return *it;
  };
  try {
    m.format_version = field("format_version").get<int>();
    if (m.format_version != kBundleFormatVersion)
      throw BundleError(file + ": bundle format version " + std::to_string(m.format_version) + ", this build reads " +
                        std::to_string(kBundleFormatVersion));
    m.kind = field("kind").get<std::string>();
    if (m.kind != "backbone" && m.kind != "scene")
      throw BundleError(file + ": manifest kind '" + m.kind + "' (expected backbone or scene)");
    m.scene = field("scene").get<std::string>();
    m.version = field("version").get<std::string>();
    m.profile = Profile::from_json(field("profile"));
    m.global_head = field("global_head").get<std::string>();
    if (m.global_head != "reloc" && m.global_head != "lightloc")
      throw BundleError(file + ": global_head '" + m.global_head + "' (expected reloc or lightloc)");
    m.lfe = field("lfe").get<bool>();
    m.num_clusters = field("num_clusters").get<int>();
    if (m.num_clusters < 0 || m.num_clusters > 100000) throw BundleError(file + ": num_clusters out of range");
    if (m.kind == "backbone") {
      m.voxel_size = field("voxel_size").get<float>();
      if (!(m.voxel_size > 0.f && m.voxel_size < 100.f)) throw BundleError(file + ": voxel_size must be in (0, 100) m");
    } else if (const auto v = j.find("voxel_size"); v == j.end()) {
      m.voxel_size = 0.f;  // the backbone's (load_scene resolves it)
    } else {
      // A scene's own voxel size: bounded so a hostile manifest cannot ask for absurd grids.
      const double vs = v->is_number() ? v->get<double>() : std::numeric_limits<double>::quiet_NaN();
      if (!(vs >= kMinSceneVoxelSize && vs <= kMaxSceneVoxelSize))
        throw BundleError(file + ": manifest field 'voxel_size' must be a number in [" + num(kMinSceneVoxelSize) +
                          ", " + num(kMaxSceneVoxelSize) + "] m, got " + shown(*v));
      m.voxel_size = static_cast<float>(vs);
    }
    if (const auto sv = j.find("solver"); sv != j.end()) m.solver = solver_from_json(*sv, file);
    if (const auto h = j.find("backbone_sha256"); h != j.end()) {
      if (!is_sha256_hex(*h))
        throw BundleError(file + ": manifest field 'backbone_sha256' must be 64 lowercase hex digits, got " +
                          shown(*h));
      m.backbone_sha256 = h->get<std::string>();
    }
    if (const auto g = j.find("gate"); g != j.end()) {
      if (m.kind != "scene")
        throw BundleError(file + ": manifest field 'gate' in a " + m.kind + " bundle (scenes only)");
      m.gate = ConfidenceGate::from_json(*g, file);
    }
    const json& cm = field("coord_mean");
    if (!cm.is_array() || cm.size() != 3) throw BundleError(file + ": coord_mean must be [x, y, z]");
    m.coord_mean = {cm[0].get<double>(), cm[1].get<double>(), cm[2].get<double>()};
    m.training = field("training");
    m.checksum = field("checksum").get<std::string>();
  } catch (const BundleError&) {
    throw;
  } catch (const std::exception& e) {
    throw BundleError(file + ": bad manifest: " + e.what());
  }
  return m;
}

BundleManifest manifest_of(const SafetensorsFile& f, const std::string& name) {
  auto it = f.metadata.find("manifest");
  if (it == f.metadata.end()) fail(name, "no manifest in __metadata__ (not a ReLoc bundle)");
  if (!depth_ok(it->second.data(), it->second.size())) fail(name, "manifest JSON nested too deeply");
  json j = json::parse(it->second, nullptr, false);
  if (j.is_discarded()) fail(name, "manifest is not valid JSON");
  BundleManifest m = BundleManifest::from_json(j, name);
  const std::string got = checksum_string(f.data);
  if (m.checksum != got)
    fail(name, "checksum mismatch: manifest says " + m.checksum + ", data is " + got + " (corrupt or modified file)");
  return m;
}

BundleManifest read_manifest(const std::string& path) { return manifest_of(read_safetensors(path), path); }

void write_bundle_with_gate(const std::string& in, const std::string& out, const ConfidenceGate& gate) {
  // Checked by the manifest's rules before anything is written.
  const ConfidenceGate checked = ConfidenceGate::from_json(gate.to_json(), out);
  SafetensorsFile f = read_safetensors(in);
  const BundleManifest m = manifest_of(f, in);  // a valid bundle, checksum included
  if (m.kind != "scene") throw BundleError(in + ": a " + m.kind + " bundle; a gate belongs in a scene bundle");
  // Edit the manifest JSON itself, so fields this build does not know are kept too.
  json j = json::parse(f.metadata.at("manifest"));
  j["gate"] = checked.to_json();
  // The writer lays tensors out in name order; a bundle laid out otherwise (not ours) gets the
  // checksum of the data as it will be written.
  std::vector<uint8_t> data;
  data.reserve(f.data.size());
  for (const auto& [k, e] : f.tensors)
    data.insert(data.end(), f.data.begin() + long(e.begin), f.data.begin() + long(e.end));
  j["checksum"] = checksum_string(data);
  f.metadata["manifest"] = j.dump();
  write_safetensors(out, f);
  const BundleManifest back = read_manifest(out);  // what the server will read
  if (!back.gate || !(*back.gate == checked)) throw BundleError(out + ": the gate did not read back");
}

}  // namespace reloc::models
