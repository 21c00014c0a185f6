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
                 "DDS Security: this participant's bundle, or a fleet directory holding one per "
                 "identity (scripts/make-pki); default $RELOC_SECURITY_DIR, none: security off");
  app.add_option("--security-identity", config.identity,
                 "participant identity (its bundle's name in a fleet directory); default $RELOC_SECURITY_IDENTITY or "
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

namespace {

// The participant's bundle (scripts/make-pki): DIR/<identity> in a fleet directory, or DIR itself
// when it is one participant's bundle (what a deployment hands each host or container).
fs::path bundle_dir(const SecurityConfig& c) {
  std::error_code ec;
  const fs::path dir = fs::absolute(c.dir, ec);
  if (fs::is_regular_file(dir / "ca.key", ec))
    throw DdsError("DDS Security directory " + dir.string() +
                   " is of the old layout (one CA, its key beside the participants): make a new one with "
                   "scripts/make-pki");
  if (fs::is_regular_file(dir / "cert.pem", ec)) return dir;  // a participant's own bundle
  // The identity names a sub-directory: a name with separators or dots could point anywhere.
  if (c.identity.empty() ||
      c.identity.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") !=
          std::string::npos)
    throw DdsError("bad DDS Security identity '" + c.identity + "' (letters, digits, _ and - only)");
  if (fs::is_regular_file(dir / c.identity / "cert.pem", ec)) return dir / c.identity;
  throw DdsError("DDS Security: no bundle for identity '" + c.identity + "' in " + dir.string() + " (neither " +
                 (dir / c.identity / "cert.pem").string() + " nor " + (dir / "cert.pem").string() +
                 "; scripts/make-pki --out DIR creates the fleet PKI)");
}

}  // namespace

void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const SecurityConfig& c) {
  if (!enabled(c)) return;
  const fs::path bundle = bundle_dir(c);
  std::error_code ec;
  const char* names[] = {"identity_ca.pem", "permissions_ca.pem", "governance.p7s", "cert.pem",
                         "key.pem",         "permissions.p7s"};
  for (const char* n : names)
    if (!fs::is_regular_file(bundle / n, ec))
      throw DdsError("DDS Security file missing: " + (bundle / n).string() + " (scripts/make-pki writes the bundle)");
  // Fast DDS reports security failures only through its own log, off by default.
  if (std::getenv("RELOC_DDS_VERBOSE")) eprosima::fastdds::dds::Log::SetVerbosity(eprosima::fastdds::dds::Log::Warning);
  // Fast DDS strips "file://" and opens the rest: "file://" + an absolute path.
  auto uri = [&bundle](const char* n) { return "file://" + (bundle / n).string(); };
  auto& props = qos.properties().properties();
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", uri("identity_ca.pem"));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri("cert.pem"));
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", uri("key.pem"));
  // A peer whose certificate the identity CA revoked fails authentication.
  const bool with_crl = fs::is_regular_file(bundle / "crl.pem", ec);
  if (with_crl) props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_crl", uri("crl.pem"));
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri("permissions_ca.pem"));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", uri("governance.p7s"));
  props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", uri("permissions.p7s"));
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  spdlog::info("DDS Security on: identity '{}', bundle {}{}", c.identity, bundle.string(),
               with_crl ? "" : " (no crl.pem: revoked peers are not refused)");
}

}  // namespace reloc::dds
