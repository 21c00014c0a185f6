#pragma once
// Model bundles: safetensors files (8-byte LE header length, JSON header with dtype / shape /
// data_offsets per tensor, raw little-endian data) whose "__metadata__" holds {"manifest": <JSON
// string>} so Python's `safetensors` reads them unchanged. One backbone bundle is shared by all
// scenes; each scene has its own bundle (global head, LFE, regressor). Torch-free: services and the
// fuzzer include this; the torch side (module <-> bundle) is in model_io.hpp.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "reloc/models/profile.hpp"

namespace reloc {

// Every bundle problem (I/O, format, shape, dtype, checksum, profile mismatch) with a precise message:
// "<file>: tensor 'regressor.out.weight': expected shape [3, 64], got [3, 32]".
class BundleError : public std::runtime_error {
 public:
  explicit BundleError(const std::string& what) : std::runtime_error(what) {}
};

namespace models {

constexpr int kBundleFormatVersion = 1;

// A scene manifest's voxel_size, when present, must be in this range (m); a hostile value gets a
// BundleError naming the field.
constexpr float kMinSceneVoxelSize = 0.01f, kMaxSceneVoxelSize = 10.f;
// Solver thresholds in a manifest, when present, must be in this range (m).
constexpr double kMinSolverThreshold = 1e-3, kMaxSolverThreshold = 100.0;

// Per-scene solver thresholds (m), written by the trainer with scene_geometry = "auto". 0 = not
// set (bundles from before these fields, or trained with fixed geometry): the Localizer's
// LocalizerOptions value applies. JSON: "solver": {"sc2pcr_d_thre": .., ...}, unset keys omitted.
struct SolverThresholds {
  double sc2pcr_d_thre = 0;  // Sc2PcrParams::d_thre
  double sc2pcr_inlier_threshold = 0;  // Sc2PcrParams::inlier_threshold
  double ransac_inlier_threshold = 0;  // RansacParams::inlier_threshold
  bool empty() const { return sc2pcr_d_thre == 0 && sc2pcr_inlier_threshold == 0 && ransac_inlier_threshold == 0; }
};

// A manifest's confidence gate, when present, must have min_inliers in [0, kMaxGateInliers].
constexpr int kMaxGateInliers = 1000000;

// The server's confidence gate calibrated for this scene (`reloc_eval calibrate-gate`, stored by
// `reloc_model set-gate`): a pose is answered `ok` when inliers >= min_inliers and inlier_ratio >=
// min_inlier_ratio, else `low_confidence`. JSON "gate": {"min_inliers": .., "min_inlier_ratio": ..,
// "target_precision": .., "precision": .., "coverage": .., "date": "..", "sequences": [..]}; a
// manifest without the key has no gate (the server's own thresholds apply).
struct ConfidenceGate {
  int min_inliers = 0;  // [0, kMaxGateInliers]
  double min_inlier_ratio = 0;  // [0, 1]
  // Provenance: the calibration's precision target, its precision and coverage on the calibration
  // queries (all in [0, 1], target > 0), when (ISO 8601) and on which sequences.
  double target_precision = 0;
  double precision = 0, coverage = 0;
  std::string date;
  std::vector<std::string> sequences;

  nlohmann::json to_json() const;
  // Every field required but "sequences"; unknown fields and out-of-range values: BundleError
  // "<file>: gate field 'min_inliers' must be an integer in [0, 1000000], got -3".
  static ConfidenceGate from_json(const nlohmann::json& j, const std::string& file);
  bool operator==(const ConfidenceGate& o) const;
};

// The gate of a `reloc_eval calibrate-gate` JSON (reachable, with a gate). Throws BundleError
// naming the file: not JSON, no gate reached the target, missing or out-of-range values.
ConfidenceGate gate_from_calibration(const nlohmann::json& calibration, const std::string& file);

struct BundleManifest {
  int format_version = kBundleFormatVersion;
  std::string kind;  // "backbone" or "scene"
  std::string scene;  // scene bundles only
  std::string version;  // model version string (e.g. a timestamp or training job id)
  Profile profile;
  std::string global_head = "reloc";  // "reloc" or "lightloc" (scene bundles)
  bool lfe = true;
  int num_clusters = 0;  // LightLoc head: cluster count C
  // Backbone: the voxel size it was trained at. Scene: the voxel size its queries are voxelized at
  // (the Localizer follows it per scene). A scene manifest without the field decodes as 0 = the
  // backbone's (load_scene resolves it); 0 is never written.
  float voxel_size = 0.25f;
  SolverThresholds solver;  // scene bundles: per-scene solver thresholds (see above)
  // Scene bundles: SHA-256 (64 lowercase hex digits) of the backbone file it was trained against;
  // the server compares it with its own backbone's bytes, so a copy at another path is the same
  // backbone. Empty: a bundle from before the field, or an untrained `reloc_model init` scene.
  std::string backbone_sha256;
  std::optional<ConfidenceGate> gate;  // scene bundles: the calibrated confidence gate (see above)
  Eigen::Vector3d coord_mean = Eigen::Vector3d::Zero();  // regressor output + mean = world xyz
  nlohmann::json training = nlohmann::json::object();  // free-form training data summary
  std::string checksum;  // "crc32:xxxxxxxx" of the data section (filled by the writer)

  nlohmann::json to_json() const;
  // Throws BundleError naming the field.
  static BundleManifest from_json(const nlohmann::json& j, const std::string& file);
};

enum class DType { kF32, kF64, kI32, kI64, kU8 };
const char* dtype_name(DType t);  // safetensors spelling: "F32", "I64", ...
std::size_t dtype_size(DType t);

struct TensorEntry {
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;
  std::size_t begin = 0, end = 0;  // byte offsets into the data section
  std::size_t numel() const;
};

// A decoded safetensors file: the entries plus the raw data section (copied).
struct SafetensorsFile {
  std::map<std::string, std::string> metadata;  // "__metadata__" (string -> string)
  std::map<std::string, TensorEntry> tensors;
  std::vector<uint8_t> data;
  const uint8_t* ptr(const TensorEntry& e) const { return data.data() + e.begin; }
};

// Safe on arbitrary bytes (fuzzed): bounds-checks the header length, parses the JSON without
// exceptions escaping as anything but BundleError, checks every dtype/shape/offset (no overlap, in
// range, size == numel * dtype size). `name` is used in messages.
SafetensorsFile decode_safetensors(const uint8_t* bytes, std::size_t size, const std::string& name);
std::vector<uint8_t> encode_safetensors(const SafetensorsFile& f);  // recomputes offsets in map order
SafetensorsFile read_safetensors(const std::string& path);  // throws BundleError
void write_safetensors(const std::string& path, const SafetensorsFile& f);  // atomic (tmp + rename)

uint32_t crc32(const uint8_t* data, std::size_t size);
std::string checksum_string(const std::vector<uint8_t>& data);  // "crc32:xxxxxxxx"

// Reads only the header + manifest (verifies the checksum too). Throws BundleError.
BundleManifest read_manifest(const std::string& path);
// Parses and validates the manifest of a decoded file (checksum included).
BundleManifest manifest_of(const SafetensorsFile& f, const std::string& name);

// Writes scene bundle `in` to `out` with its manifest's "gate" set to `gate` (replacing one there):
// the tensors and every other manifest field are kept as they are. Throws BundleError (not a
// valid scene bundle, cannot write); `out` may be `in`.
void write_bundle_with_gate(const std::string& in, const std::string& out, const ConfidenceGate& gate);

}  // namespace models
}  // namespace reloc
