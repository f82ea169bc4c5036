#include "pipeline/dds/dds_security.h"

#include <dds/security/dds_security_api_defs.h>

#include <filesystem>

namespace echosight::dds {

const char* security_plugin_dir() { return ECHOSIGHT_DDS_SECURITY_PLUGIN_DIR; }

namespace {

std::string file_uri(const std::filesystem::path& p) {
  if (!std::filesystem::exists(p))
    throw std::runtime_error("DDS Security: " + p.string() +
                             " is missing (run scripts/dds-security-setup)");
  return "file:" + std::filesystem::absolute(p).string();
}

}  // namespace

Qos secure_participant_qos(const std::string& dir, const std::string& identity) {
  namespace fs = std::filesystem;
  const fs::path d(dir), id = fs::path(dir) / identity;
  Qos q;
  auto set = [&q](const char* name, const std::string& value) {
    dds_qset_prop(q.raw(), name, value.c_str());
  };
  const std::string lib = security_plugin_dir();
  set(DDS_SEC_PROP_AUTH_LIBRARY_PATH, lib + "/libdds_security_auth.so");
  set(DDS_SEC_PROP_AUTH_LIBRARY_INIT, "init_authentication");
  set(DDS_SEC_PROP_AUTH_LIBRARY_FINALIZE, "finalize_authentication");
  set(DDS_SEC_PROP_CRYPTO_LIBRARY_PATH, lib + "/libdds_security_crypto.so");
  set(DDS_SEC_PROP_CRYPTO_LIBRARY_INIT, "init_crypto");
  set(DDS_SEC_PROP_CRYPTO_LIBRARY_FINALIZE, "finalize_crypto");
  set(DDS_SEC_PROP_ACCESS_LIBRARY_PATH, lib + "/libdds_security_ac.so");
  set(DDS_SEC_PROP_ACCESS_LIBRARY_INIT, "init_access_control");
  set(DDS_SEC_PROP_ACCESS_LIBRARY_FINALIZE, "finalize_access_control");
  set(DDS_SEC_PROP_AUTH_IDENTITY_CA, file_uri(d / "ca" / "identity_ca.pem"));
  set(DDS_SEC_PROP_AUTH_IDENTITY_CERT, file_uri(id / "cert.pem"));
  set(DDS_SEC_PROP_AUTH_PRIV_KEY, file_uri(id / "key.pem"));
  set(DDS_SEC_PROP_ACCESS_PERMISSIONS_CA, file_uri(d / "ca" / "permissions_ca.pem"));
  set(DDS_SEC_PROP_ACCESS_GOVERNANCE, file_uri(d / "governance.p7s"));
  set(DDS_SEC_PROP_ACCESS_PERMISSIONS, file_uri(id / "permissions.p7s"));
  return q;
}

}  // namespace echosight::dds
