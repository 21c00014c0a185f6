// A ScanRequest as the server's DataReader gets it: the sample's CDR bytes through the type the
// participant registers (the generated deserializer, its exceptions caught), then the server's
// validation, then (when accepted) the conversion and the voxelizing the server does next.
// Whatever the bytes, nothing may crash or allocate past the sample; an accepted request must give
// exactly num_points finite points within the limits.
#include <cmath>
#include <cstdlib>

#include "LocalizationPubSubTypes.h"
#include "cdr_sample.hpp"
#include "reloc/core/voxelize.hpp"
#include "reloc/dds/convert.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  reloc::msg::ScanRequest req;
  if (!reloc::fuzz::deserialize_sample<reloc::msg::ScanRequestPubSubType>(data, size, req)) return 0;  // dropped

  reloc::dds::ScanLimits limits;
  limits.min_points = 1;
  limits.max_points = 100'000;  // the fuzzer's inputs are at most ~64 KB anyway
  const auto voxel_of = [](const std::string& scene) -> std::optional<float> {
    if (scene == "town") return 0.25f;
    return std::nullopt;
  };
  if (reloc::dds::validate_scan_request(req, limits, voxel_of)) return 0;  // answered with a status

  const reloc::PointCloud cloud = reloc::dds::scan_request_to_cloud(req);
  if (cloud.size() != req.num_points() || cloud.size() > limits.max_points) std::abort();
  for (const auto& p : cloud.xyz)
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > limits.max_abs_coordinate) std::abort();
  const reloc::VoxelGrid grid = reloc::voxelize(cloud, 0.25f);
  if (grid.size() == 0 || grid.size() > cloud.size()) std::abort();
  return 0;
}
