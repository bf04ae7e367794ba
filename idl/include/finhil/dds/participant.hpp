#pragma once
// finhil::dds::Participant — one DDS domain participant configured ONLY from a finhil XML profile file.
//
// Profile file resolution (first match wins; the chosen file must load, or the constructor throws — there is
// no fallback to Fast DDS's builtin transports):
//   1. ParticipantOptions::profile_file (explicit path)
//   2. env FINHIL_DDS_PROFILE
//   3. <source tree>/config/dds/localhost.xml (path embedded at build time), if it exists
//   4. <install prefix>/share/finhil/config/dds/localhost.xml (embedded at build time), if it exists
// `${NAME}` in a profile file is replaced by the environment variable NAME before loading (unset → error);
// lan.xml uses ${FINHIL_DDS_INTERFACE} for the interface address.
// Domain id: ParticipantOptions::domain_id if >= 0, else env FINHIL_DDS_DOMAIN, else 42 (range 0..232).
// Partition (run group, isolates parallel runs on one domain): ParticipantOptions::partition if not empty,
// else env FINHIL_DDS_PARTITION, else "finhil". Every Writer/Reader of a participant is in its partition.
// Only one profile file per process: a second participant must use the same file (and security role).
// DDS-Security: ParticipantOptions::security_dir (a `finhil security init` directory) selects
// <source tree or install prefix>/config/dds/secure.xml unless profile_file is given, verifies the directory
// for security_role first (security.hpp: chain, signatures; errors name the file) and fills the profile's
// ${FINHIL_SECURITY_DIR} / ${FINHIL_SECURITY_ROLE}. The profile must then configure the dds.sec.* plugins.

#include <map>
#include <memory>
#include <string>
#include <string_view>

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Publisher;
class Subscriber;
class Topic;
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace finhil::dds {

inline constexpr int kDefaultDomainId = 42;
inline constexpr std::string_view kDefaultPartition = "finhil";
inline constexpr std::string_view kEnvDomain = "FINHIL_DDS_DOMAIN";
inline constexpr std::string_view kEnvProfile = "FINHIL_DDS_PROFILE";
inline constexpr std::string_view kEnvPartition = "FINHIL_DDS_PARTITION";

struct ParticipantOptions {
  int domain_id = -1;        // < 0: env FINHIL_DDS_DOMAIN, else 42
  std::string profile_file;  // empty: env FINHIL_DDS_PROFILE, else the built-in default path
  std::string name = "finhil";  // participant name (shown by discovery tools)
  std::string partition;     // empty: env FINHIL_DDS_PARTITION, else "finhil"
  std::string security_dir;  // empty: no DDS-Security; else the security directory (see above)
  std::string security_role; // the identity in security_dir: bench, plant, controller or observer
  /// > 0: this participant's lease [s] instead of the profile's (announced every lease / 4): the others remove
  /// it that long after it died. The bench's slot uses 0.6 s, so attached nodes lose a killed bench within 1 s.
  double lease_s = 0.0;
};

// The resolution rules above, usable on their own (throw std::runtime_error naming the env var / path).
std::string resolve_profile_file(const std::string& explicit_path);
int resolve_domain_id(int explicit_id);
std::string resolve_partition(const std::string& explicit_partition);
// The default profile paths embedded at build time (source tree, install tree).
std::string default_source_profile();
std::string default_install_profile();
// The DDS-Security profile paths (secure.xml beside the default profiles).
std::string default_secure_source_profile();
std::string default_secure_install_profile();
// resolve_profile_file for a secure participant: the explicit path, else the first secure.xml that exists.
std::string resolve_secure_profile_file(const std::string& explicit_path);
// Read a profile and substitute ${NAME}: from `vars` first, else the environment (throws naming the file /
// the variable).
std::string read_profile_text(const std::string& path, const std::map<std::string, std::string>& vars = {});

class Participant {
 public:
  // Throws std::runtime_error (message names the profile file) when the profile cannot be read or parsed,
  // lacks the "finhil_participant" profile, keeps builtin transports, or the participant cannot be created.
  explicit Participant(const ParticipantOptions& options = {});
  // Defaults for everything but the participant name (domain, profile, partition from env / defaults).
  explicit Participant(std::string_view name);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  int domain_id() const { return domain_id_; }
  const std::string& profile_file() const { return profile_file_; }
  const std::string& partition() const { return partition_; }
  const std::string& name() const { return name_; }
  // True when the participant runs DDS-Security (its profile configures the dds.sec.* plugins).
  bool secure() const { return secure_; }
  const std::string& security_role() const { return security_role_; }

  // Native access for advanced use (owned by this Participant).
  eprosima::fastdds::dds::DomainParticipant* native() const { return participant_; }
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }

  // Topic `topic_name` of the type made by `make_type` (registered once per type name); used by Writer/Reader.
  eprosima::fastdds::dds::Topic* topic(std::string_view topic_name,
                                       eprosima::fastdds::dds::TopicDataType* (*make_type)());

 private:
  struct TopicTable;
  int domain_id_ = kDefaultDomainId;
  std::string profile_file_;
  std::string partition_;
  std::string name_;
  bool secure_ = false;
  std::string security_role_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::unique_ptr<TopicTable> topics_;
};

}  // namespace finhil::dds
