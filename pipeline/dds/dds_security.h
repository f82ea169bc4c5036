#pragma once
// DDS Security (docs/dds-security.md): builds the participant QoS that loads the three plugins
// Debian's Cyclone ships (authentication, cryptography, access control) and points them at one
// identity made by scripts/dds-security-setup:
//   DIR/ca/identity_ca.pem, DIR/ca/permissions_ca.pem, DIR/governance.p7s,
//   DIR/<identity>/cert.pem, DIR/<identity>/key.pem, DIR/<identity>/permissions.p7s
// A participant made with this QoS only talks to participants authenticated by the same CA and
// allowed by the signed permissions; with the governance file's protection kinds every topic is
// encrypted and signed.
#include <string>

#include "pipeline/dds/dds_entity.h"

namespace echosight::dds {

// Folder of the plugins (CMake found it; Debian: /usr/lib/<triplet>/libddsc0debian).
const char* security_plugin_dir();
// Throws std::runtime_error naming the missing file when the folder is incomplete.
Qos secure_participant_qos(const std::string& dir, const std::string& identity);

}  // namespace echosight::dds
