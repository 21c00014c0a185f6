// reloc_model: inspect bundles/profiles (parameters, bytes, FLOPs) and create random bundles.
//   reloc_model info --profile paper [--voxels 25000] [--scan FILE]
//   reloc_model info BUNDLE.safetensors [--voxels N]
//   reloc_model init --profile tiny --out DIR --scene S [--seed N] [--head reloc|lightloc]
//   reloc_model set-gate --bundle IN --gate GATE.json --out OUT   (GATE.json: `reloc_eval calibrate-gate`)
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "reloc/io/cloud_io.hpp"
#include "reloc/models/model_io.hpp"

using namespace reloc;
using namespace reloc::models;

namespace {

// The occupancy assumption: a real HDL-64 scan (shared data) if available, else --scan.
PointCloud reference_scan(const std::string& scan) {
  if (!scan.empty()) return read_cloud(scan);
  const char* env = std::getenv("RELOC_SHARED_DATA");
  const std::string dir = std::string(env ? env : "/work/shared/data") + "/kitti-raw-hdl64";
  const std::string f = dir + "/0000000000.pcd";
  if (!std::filesystem::exists(f))
    throw std::runtime_error("no reference scan: pass --scan FILE (looked for " + f + ")");
  return read_pcd(f);
}

void print_params(const std::string& title, torch::nn::Module& m) {
  std::printf("%s: %.3f M parameters\n", title.c_str(), count_parameters(m) / 1e6);
  for (const auto& c : m.named_children())
    std::printf("  %-10s %12lld\n", c.key().c_str(), static_cast<long long>(count_parameters(*c.value())));
}

// Stores the gate of a `reloc_eval calibrate-gate` JSON in a copy of a scene bundle.
int set_gate(const std::string& in, const std::string& gate_file, const std::string& out) {
  std::ifstream f(gate_file);
  if (!f) throw std::runtime_error(gate_file + ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(ss.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw std::runtime_error(gate_file + ": not valid JSON");
  const ConfidenceGate g = gate_from_calibration(j, gate_file);
  write_bundle_with_gate(in, out, g);
  std::printf("%s: gate min_inliers %d, min_inlier_ratio %g (target precision %g: precision %g, coverage %g, %s)\n",
              out.c_str(), g.min_inliers, g.min_inlier_ratio, g.target_precision, g.precision, g.coverage,
              g.date.c_str());
  return 0;
}

int info(const std::string& bundle, const std::string& profile_name, long voxels, const std::string& scan,
         float voxel_size) {
  Profile p;
  BundleManifest man;
  std::size_t bytes_bb = 0, bytes_scene = 0;
  bool from_bundle = !bundle.empty();
  if (from_bundle) {
    man = read_manifest(bundle);
    p = man.profile;
    if (man.voxel_size > 0) voxel_size = man.voxel_size;  // a scene without one: the backbone's (--voxel-size)
    std::printf("bundle %s: kind %s, scene '%s', version '%s', head %s, lfe %s, %zu bytes\n", bundle.c_str(),
                man.kind.c_str(), man.scene.c_str(), man.version.c_str(), man.global_head.c_str(),
                man.lfe ? "on" : "off", static_cast<std::size_t>(std::filesystem::file_size(bundle)));
    std::printf("coord mean (%.3f, %.3f, %.3f), checksum %s, training %s\n", man.coord_mean.x(), man.coord_mean.y(),
                man.coord_mean.z(), man.checksum.c_str(), man.training.dump().c_str());
    if (!man.solver.empty())
      std::printf(
          "scene solver thresholds: SC2-PCR d_thre %g m, inlier %g m; RANSAC inlier %g m (0 = the Localizer's)\n",
          man.solver.sc2pcr_d_thre, man.solver.sc2pcr_inlier_threshold, man.solver.ransac_inlier_threshold);
    if (man.gate)
      std::printf(
          "confidence gate: min_inliers %d, min_inlier_ratio %g (calibrated %s: target precision %g, "
          "precision %g, coverage %g)\n",
          man.gate->min_inliers, man.gate->min_inlier_ratio, man.gate->date.c_str(), man.gate->target_precision,
          man.gate->precision, man.gate->coverage);
  } else {
    p = Profile::builtin(profile_name);
    man.global_head = "reloc";
  }
  std::printf("profile %s: %s\n", p.name.c_str(), p.to_json().dump().c_str());
  Backbone bb(p);
  SceneModel sm(p, man.global_head, from_bundle ? man.lfe : true, std::max(1, man.num_clusters));
  print_params("backbone", *bb);
  print_params("scene model", *sm);
  // Bytes on disk: write both to a temp dir (exactly what a trainer would produce).
  const auto tmp = std::filesystem::temp_directory_path() / ("reloc_model_info_" + std::to_string(::getpid()));
  BundleManifest m;
  m.kind = "backbone";
  m.profile = p;
  bytes_bb = save_module((tmp / "b.safetensors").string(), *bb, m);
  m.kind = "scene";
  m.scene = "x";
  m.global_head = sm->global_head;
  m.lfe = sm->use_lfe;
  m.num_clusters = sm->num_clusters;
  bytes_scene = save_module((tmp / "s.safetensors").string(), *sm, m);
  std::filesystem::remove_all(tmp);
  std::printf("bytes on disk: backbone %zu, scene %zu\n", bytes_bb, bytes_scene);

  const PointCloud cloud = reference_scan(scan);
  const VoxelGrid grid = voxelize(cloud, voxel_size);
  torch::NoGradGuard ng;
  const SparseTensor x = make_input({&grid}, torch::kCPU);
  const FlopReport r = count_flops(bb, *sm, x);
  // Conv pairs and cells scale linearly with the voxel count at fixed occupancy pattern; the LFE's
  // attention term quadratically.
  const double s = voxels > 0 ? double(voxels) / double(r.voxels) : 1.0;
  const double M = double(r.cells) * s;
  const double lfe_quad = sm->lfe ? 4.0 * double(r.cells) * double(r.cells) * p.d : 0.0;
  const double lfe = sm->lfe ? (double(r.lfe) - lfe_quad) * s + 4.0 * M * M * p.d : 0.0;
  std::printf("FLOPs per scan (occupancy measured on %s: %lld voxels, %lld stride-8 cells at %.2f m%s):\n",
              scan.empty() ? "kitti-raw-hdl64/0000000000.pcd" : scan.c_str(), static_cast<long long>(r.voxels),
              static_cast<long long>(r.cells), voxel_size,
              voxels > 0 ? (", scaled linearly to " + std::to_string(voxels) + " voxels").c_str() : "");
  for (const auto& [n, f] : r.convs) std::printf("  %-10s %9.3f GFLOP\n", n.c_str(), f * s / 1e9);
  std::printf(
      "  backbone   %9.3f GFLOP\n  global     %9.3f GFLOP\n  lfe        %9.3f GFLOP\n"
      "  regressor  %9.3f GFLOP\n  total      %9.3f GFLOP\n",
      r.backbone * s / 1e9, r.global * s / 1e9, lfe / 1e9, r.regressor * s / 1e9,
      (r.backbone * s + r.global * s + lfe + r.regressor * s) / 1e9);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ReLoc model bundles: info, random initialisation, the confidence gate"};
  app.require_subcommand(1);
  auto* inf = app.add_subcommand("info", "parameters per module, bytes on disk, FLOPs per scan");
  std::string bundle, profile = "paper", scan;
  long voxels = 0;
  float voxel_size = 0.25f;
  inf->add_option("bundle", bundle, "a backbone or scene bundle (.safetensors)");
  inf->add_option("--profile", profile, "built-in profile when no bundle is given (paper, cpu, tiny)");
  inf->add_option("--voxels", voxels, "report FLOPs scaled to this many input voxels");
  inf->add_option("--scan", scan, "scan whose occupancy defines the FLOP count (default: a KITTI HDL-64 scan)");
  inf->add_option("--voxel-size", voxel_size, "voxel size (m) for --profile");
  auto* ini = app.add_subcommand("init", "write randomly initialised (seeded) backbone + scene bundles");
  std::string out, scene = "scene", head = "reloc";
  uint64_t seed = 0;
  int clusters = 25;
  bool no_lfe = false;
  ini->add_option("--profile", profile, "built-in profile")->required();
  ini->add_option("--out", out, "output directory")->required();
  ini->add_option("--scene", scene, "scene name");
  ini->add_option("--seed", seed, "RNG seed");
  ini->add_option("--head", head, "global head: reloc or lightloc")->check(CLI::IsMember({"reloc", "lightloc"}));
  ini->add_option("--clusters", clusters, "LightLoc cluster count");
  ini->add_flag("--no-lfe", no_lfe, "scene model without local feature enhancement");
  ini->add_option("--voxel-size", voxel_size, "voxel size (m)");
  auto* sg = app.add_subcommand("set-gate",
                                "write a scene bundle with the confidence gate of a `reloc_eval calibrate-gate` JSON "
                                "(tensors and every other manifest field kept); the server uses it unless given "
                                "--min-inliers / --min-inlier-ratio");
  std::string gate_in, gate_json, gate_out;
  sg->add_option("--bundle", gate_in, "scene bundle (.safetensors)")->required();
  sg->add_option("--gate", gate_json, "calibration JSON (`reloc_eval calibrate-gate --out`)")->required();
  sg->add_option("--out", gate_out, "bundle to write (may be --bundle)")->required();
  CLI11_PARSE(app, argc, argv);
  try {
    if (inf->parsed()) return info(bundle, profile, voxels, scan, voxel_size);
    if (sg->parsed()) return set_gate(gate_in, gate_json, gate_out);
    const InitPaths p = init_random_bundles(Profile::builtin(profile), out, scene, seed, head,
                                            head == "lightloc" ? false : !no_lfe, clusters, voxel_size);
    std::printf("%s\n%s\n", p.backbone.c_str(), p.scene.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reloc_model: %s\n", e.what());
    return 1;
  }
}
