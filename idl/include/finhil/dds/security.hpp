#pragma once
// finhil::dds::security — the files behind DDS-Security (Fast DDS builtin plugins PKI-DH, Access-Permissions,
// AES-GCM-GMAC) and the checks run before a secure participant starts. docs/dds-qos.md "Security".
//
// A security directory DIR holds (made by `finhil security init DIR`):
//   ca.cert.pem, ca.key.pem (0600)          one ECDSA P-256 CA: identity CA AND permissions CA
//   ROLE.cert.pem, ROLE.key.pem (0600)      an identity per role, subject "CN=finhil-ROLE", signed by the CA
//   governance.xml, governance.p7s          the domain rule (S/MIME signed by the CA; the .xml is for reading)
//   ROLE.permissions.xml, .p7s              what ROLE may publish / subscribe (S/MIME signed by the CA)
// for ROLE in kRoles. config/dds/secure.xml refers to them through ${FINHIL_SECURITY_DIR}/${FINHIL_SECURITY_ROLE}.
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace finhil::dds::security {

/// The roles `init` makes an identity for. observer: subscribes to every topic, publishes none (a recorder).
inline constexpr std::string_view kRoles[] = {"bench", "plant", "controller", "observer"};
/// The domain ids the governance and permissions cover (every domain a finhil participant may use).
inline constexpr int kDomainMin = 0;
inline constexpr int kDomainMax = 232;
/// The profile variables config/dds/secure.xml uses (filled by Participant from ParticipantOptions).
inline constexpr std::string_view kVarDir = "FINHIL_SECURITY_DIR";
inline constexpr std::string_view kVarRole = "FINHIL_SECURITY_ROLE";

/// Setup errors; the message names the file (and what is wrong with it).
class SecurityError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The file names inside DIR.
std::string ca_cert_path(const std::string& dir);
std::string ca_key_path(const std::string& dir);
std::string cert_path(const std::string& dir, std::string_view role);
std::string key_path(const std::string& dir, std::string_view role);
std::string governance_path(const std::string& dir, bool signed_doc = true);
std::string permissions_path(const std::string& dir, std::string_view role, bool signed_doc = true);

/// True when `role` is one of kRoles.
bool known_role(std::string_view role);

/// The documents (pure text, no I/O). Topics each role may publish / subscribe: permissions_xml's table.
std::string governance_xml(int domain_min = kDomainMin, int domain_max = kDomainMax);
/// `not_before` / `not_after`: "YYYY-MM-DDThh:mm:ss" (UTC).
std::string permissions_xml(std::string_view role, const std::string& not_before, const std::string& not_after,
                            int domain_min = kDomainMin, int domain_max = kDomainMax);
/// The topics `role` may publish and subscribe to (empty for an unknown role).
std::vector<std::string> publish_topics(std::string_view role);
std::vector<std::string> subscribe_topics(std::string_view role);

struct InitOptions {
  std::string dir;
  bool force = false;      ///< overwrite the files of an existing DIR (else: refuse a DIR that has entries)
  int valid_days = 3650;   ///< certificates and permissions grants
};
/// Creates DIR (0700) and every file above; returns the paths written, in order. Throws SecurityError naming
/// the file or DIR.
std::vector<std::string> init(const InitOptions& options);

/// One verified item of a security directory.
struct CheckItem {
  std::string file;
  bool ok = false;
  std::string detail;  ///< what was verified, or why it failed
};
/// Verifies DIR for `roles` (empty: every role whose certificate exists, at least one): the CA is a
/// self-signed CA certificate, each identity certificate chains to it, is valid now and matches its key;
/// governance and each permissions document carry a valid S/MIME signature by the CA, and each grant names
/// its certificate's subject. No exceptions: each failure is an item with ok = false.
std::vector<CheckItem> check(const std::string& dir, const std::vector<std::string>& roles = {});
/// check(dir, {role}); throws SecurityError with the first failing item ("FILE: why").
void require_valid(const std::string& dir, std::string_view role);

}  // namespace finhil::dds::security
