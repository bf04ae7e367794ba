// finhil::dds::Participant — participant from the finhil XML profile, one publisher and one subscriber in
// the run-group partition, topics created on demand.
#include <finhil/dds/participant.hpp>
#include <finhil/dds/security.hpp>
#include <finhil/dds/topics.hpp>

#include <cstdlib>
#include <filesystem>

#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>

#include <unistd.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

namespace fdds = eprosima::fastdds::dds;

namespace finhil::dds {

struct Participant::TopicTable {
  std::mutex mutex;
  std::map<std::string, fdds::Topic*, std::less<>> topics;
};

namespace {
// Fast DDS's log entries without ANSI colour codes (for node logs and CI output that are not a terminal).
class PlainLogConsumer final : public fdds::LogConsumer {
 public:
  void Consume(const fdds::Log::Entry& e) override {
    print_timestamp(std::cerr, e, false);
    print_header(std::cerr, e, false);
    print_message(std::cerr, e, false);
    print_context(std::cerr, e, false);
    print_new_line(std::cerr, false);
  }
};

// Once per process, before the first participant: when stderr is not a terminal, Fast DDS logs in plain text to
// stderr (its default consumer colours every line).
void plain_log_when_not_a_tty() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (::isatty(2) != 0) return;
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::make_unique<PlainLogConsumer>());
  });
}

// Loads `path` (with `vars` substituted) into Fast DDS's profile manager once per process; throws naming the
// file otherwise. `what` says which file and security role (a second, different one is refused).
void load_profile_file(const std::string& path, const std::map<std::string, std::string>& vars,
                       const std::string& what) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  if (loaded.count(what) != 0) return;
  if (!loaded.empty()) {
    throw std::runtime_error("finhil::dds: DDS profile file " + what + " requested, but this process already " +
                             "loaded " + *loaded.begin() + " (one profile file and security role per process)");
  }
  const std::string text = read_profile_text(path, vars);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  // Ours FIRST: Fast DDS keeps the first profile of a name, so a DEFAULT_FASTRTPS_PROFILES.xml in the working
  // dir or $FASTRTPS_DEFAULT_PROFILES_FILE cannot shadow finhil's profiles. Then Fast DDS's own default file
  // explicitly (create_participant would do it anyway; duplicates it holds are rejected with a logged error).
  if (factory->load_XML_profiles_string(text.c_str(), text.size()) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("finhil::dds: Fast DDS could not load the DDS profile file " + path +
                             " (XML error, see the Fast DDS log above)");
  }
  factory->load_profiles();
  loaded.insert(what);
}

bool has_property(const fdds::DomainParticipantQos& qos, const std::string& name) {
  for (const auto& p : qos.properties().properties()) {
    if (p.name() == name) return true;
  }
  return false;
}

// The profile variables of a secure participant, after verifying its security directory for its role.
std::map<std::string, std::string> security_vars(const ParticipantOptions& o) {
  if (o.security_dir.empty()) return {};
  const std::string dir = std::filesystem::absolute(o.security_dir).lexically_normal().string();
  try {
    security::require_valid(dir, o.security_role);
  } catch (const security::SecurityError& e) {
    throw std::runtime_error("finhil::dds: --security " + o.security_dir + ": " + e.what() +
                             " (nothing started; `finhil security check " + o.security_dir + "` lists every file)");
  }
  return {{std::string(security::kVarDir), dir}, {std::string(security::kVarRole), o.security_role}};
}
}  // namespace

Participant::Participant(const ParticipantOptions& options)
    : domain_id_(resolve_domain_id(options.domain_id)),
      profile_file_(options.security_dir.empty() ? resolve_profile_file(options.profile_file)
                                                 : resolve_secure_profile_file(options.profile_file)),
      partition_(resolve_partition(options.partition)),
      name_(options.name),
      topics_(std::make_unique<TopicTable>()) {
  plain_log_when_not_a_tty();
  const std::map<std::string, std::string> vars = security_vars(options);
  const bool secure = !vars.empty();
  load_profile_file(profile_file_, vars,
                    secure ? profile_file_ + " (security role " + options.security_role + ")" : profile_file_);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(std::string(kParticipantProfile), qos) !=
      ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("finhil::dds: DDS profile file " + profile_file_ + " has no participant profile \"" +
                             std::string(kParticipantProfile) + "\"");
  }
  if (qos.transport().use_builtin_transports || qos.transport().user_transports.empty()) {
    throw std::runtime_error("finhil::dds: DDS profile file " + profile_file_ + ": participant profile \"" +
                             std::string(kParticipantProfile) +
                             "\" must set useBuiltinTransports=false and list its own transports "
                             "(finhil never runs on Fast DDS's builtin transports)");
  }
  if (secure && !has_property(qos, "dds.sec.auth.plugin")) {
    throw std::runtime_error("finhil::dds: --security " + options.security_dir + " given, but DDS profile file " +
                             profile_file_ + " configures no DDS-Security plugins (dds.sec.auth.plugin ...)");
  }
  secure_ = has_property(qos, "dds.sec.auth.plugin");
  if (secure_) {  // the role of the profile's identity: the option, else the environment the profile used
    const char* env_role = std::getenv(std::string(security::kVarRole).c_str());
    security_role_ = !options.security_role.empty() ? options.security_role : env_role != nullptr ? env_role : "";
  }
  if (options.lease_s > 0.0) {
    if (!(options.lease_s >= 0.1 && options.lease_s <= 60.0))
      throw std::runtime_error("finhil::dds: participant lease " + std::to_string(options.lease_s) +
                               " s: must be in [0.1, 60] s");
    auto& d = qos.wire_protocol().builtin.discovery_config;
    d.leaseDuration = eprosima::fastrtps::Duration_t(options.lease_s);
    d.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(options.lease_s / 4.0);
  }
  qos.name(name_);
  participant_ = factory->create_participant(static_cast<fdds::DomainId_t>(domain_id_), qos);
  if (participant_ == nullptr) {
    throw std::runtime_error("finhil::dds: cannot create a participant on domain " + std::to_string(domain_id_) +
                             " with profile file " + profile_file_ +
                             (secure_ ? std::string(" (Fast DDS refused its DDS-Security configuration; see its log "
                                                    "above)")
                                      : std::string()));
  }
  fdds::PublisherQos pub_qos = participant_->get_default_publisher_qos();
  pub_qos.partition().clear();
  pub_qos.partition().push_back(partition_.c_str());
  fdds::SubscriberQos sub_qos = participant_->get_default_subscriber_qos();
  sub_qos.partition().clear();
  sub_qos.partition().push_back(partition_.c_str());
  publisher_ = participant_->create_publisher(pub_qos);
  subscriber_ = participant_->create_subscriber(sub_qos);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    participant_ = nullptr;
    throw std::runtime_error("finhil::dds: cannot create publisher/subscriber in partition \"" + partition_ + "\"");
  }
}

namespace {
ParticipantOptions named(std::string_view name) {
  ParticipantOptions o;
  o.name = std::string(name);
  return o;
}
}  // namespace

Participant::Participant(std::string_view name) : Participant(named(name)) {}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic* Participant::topic(std::string_view topic_name, fdds::TopicDataType* (*make_type)()) {
  std::lock_guard<std::mutex> lock(topics_->mutex);
  if (auto it = topics_->topics.find(topic_name); it != topics_->topics.end()) return it->second;
  fdds::TypeSupport type(make_type());
  const std::string type_name = type.get_type_name();
  if (participant_->find_type(type_name).empty() && type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("finhil::dds: cannot register type " + type_name);
  }
  const std::string name(topic_name);
  fdds::Topic* t = participant_->create_topic(name, type_name, participant_->get_default_topic_qos());
  if (t == nullptr) {
    throw std::runtime_error("finhil::dds: cannot create topic " + name + " of type " + type_name);
  }
  topics_->topics.emplace(name, t);
  return t;
}

}  // namespace finhil::dds
