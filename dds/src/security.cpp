#include "reloc/dds/security.hpp"

#include <CLI/CLI.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>

#include "reloc/dds/participant.hpp"

namespace reloc::dds {

namespace fs = std::filesystem;

void add_security_options(CLI::App& app, SecurityConfig& config) {
  app.add_option("--security-dir", config.dir,
                 "DDS Security PKI directory (scripts/make-pki); default $RELOC_SECURITY_DIR, "
                 "none: security off");
  app.add_option("--security-identity", config.identity,
                 "participant identity in the PKI directory; default $RELOC_SECURITY_IDENTITY or "
                 "derived from the robot/server id");
}

SecurityConfig resolve_security_config(SecurityConfig c, const std::string& participant_name) {
  auto env = [](const char* n) {
    const char* v = std::getenv(n);
    return std::string((v && *v) ? v : "");
  };
  if (c.dir.empty()) c.dir = env("RELOC_SECURITY_DIR");
  if (c.identity.empty()) c.identity = env("RELOC_SECURITY_IDENTITY");
  if (c.identity.empty()) {
    const auto slash = participant_name.rfind('/');
    c.identity = slash == std::string::npos ? participant_name : participant_name.substr(slash + 1);
  }
  return c;
}

void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const SecurityConfig& c) {
  if (!enabled(c)) return;
  // The identity names a sub-directory: a name with separators or dots could point anywhere.
  if (c.identity.empty() ||
      c.identity.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") !=
          std::string::npos)
    throw DdsError("bad DDS Security identity '" + c.identity + "' (letters, digits, _ and - only)");
  std::error_code ec;
  const fs::path dir = fs::absolute(c.dir, ec);
  const fs::path id = dir / c.identity;
  const fs::path files[] = {dir / "ca.pem", dir / "governance.p7s", id / "cert.pem", id / "key.pem",
                            id / "permissions.p7s"};
  for (const auto& f : files)
    if (!fs::is_regular_file(f, ec))
      throw DdsError("DDS Security file missing: " + f.string() + " (scripts/make-pki --out " + dir.string() +
                     " creates the fleet PKI)");
  // Fast DDS reports security failures only through its own log, off by default.
  if (std::getenv("RELOC_DDS_VERBOSE")) eprosima::fastdds::dds::Log::SetVerbosity(eprosima::fastdds::dds::Log::Warning);
  // Fast DDS strips "file://" and opens the rest: "file://" + an absolute path.
  auto uri = [](const fs::path& p) { return "file://" + p.string(); };
  auto& props = qos.properties().properties();
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", uri(files[0]));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(files[2]));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", uri(files[3]));
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(files[0]));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", uri(files[1]));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", uri(files[4]));
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  spdlog::info("DDS Security on: identity '{}' in {}", c.identity, dir.string());
}

}  // namespace reloc::dds
