#pragma once
// DDS Security switch (DESIGN.md section 8): PKI-DH authentication, Access-Permissions with signed
// governance/permissions, AES-GCM-GMAC crypto. Off unless a security directory is given: one
// participant's bundle as scripts/make-pki writes it (key.pem, cert.pem, identity_ca.pem,
// permissions_ca.pem, governance.p7s, permissions.p7s, crl.pem), or a fleet directory holding
// one bundle per identity (<dir>/<identity>/...).
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <string>

namespace CLI {
class App;
}

namespace reloc::dds {

struct SecurityConfig {
  std::string dir;  // empty: $RELOC_SECURITY_DIR; still empty: security off
  std::string identity;  // empty: $RELOC_SECURITY_IDENTITY, else derived from the participant name
};

// Adds --security-dir and --security-identity.
void add_security_options(CLI::App& app, SecurityConfig& config);

// Fills empty fields from the environment; the identity falls back to the participant name's
// last '/' component ("reloc_client/robot1" -> "robot1"). enabled() is false when no dir is set.
SecurityConfig resolve_security_config(SecurityConfig config, const std::string& participant_name);
inline bool enabled(const SecurityConfig& c) { return !c.dir.empty(); }

// Checks the files (a clear DdsError naming the missing one; identities cannot escape the
// directory) and adds the dds.sec.* properties to `qos`. No-op when security is off.
void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const SecurityConfig& config);

}  // namespace reloc::dds
