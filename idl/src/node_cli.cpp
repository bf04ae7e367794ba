#include "finhil/dds/node_cli.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace finhil::dds {

namespace {
void flatten(const YAML::Node& n, const std::string& prefix, std::map<std::string, std::string>& out,
             const std::string& path) {
  if (n.IsMap()) {
    for (const auto& kv : n) flatten(kv.second, prefix.empty() ? kv.first.as<std::string>()
                                                               : prefix + "." + kv.first.as<std::string>(),
                                     out, path);
  } else if (n.IsSequence()) {
    std::string joined;
    for (const auto& e : n) {
      if (!e.IsScalar()) throw ConfigError(path + ": key '" + prefix + "': list elements must be scalars");
      if (!joined.empty()) joined += ",";
      joined += e.as<std::string>();
    }
    out[prefix] = joined;
  } else if (n.IsScalar()) {
    out[prefix] = n.as<std::string>();
  } else if (n.IsNull()) {
    out[prefix] = "";
  }
}
}  // namespace

NodeConfigFile::NodeConfigFile(const std::string& path) : path_(path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path + ": cannot read the config file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": YAML error at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw ConfigError(path + ": the config file must be a YAML mapping");
  flatten(root, "", values_, path);
}

void NodeConfigFile::fail(const std::string& key, const std::string& why) const {
  const auto it = values_.find(key);
  throw ConfigError(path_ + ": key '" + key + "'" + (it != values_.end() ? ": value '" + it->second + "'" : "") +
                    ": " + why);
}

std::optional<std::string> NodeConfigFile::text(const std::string& key) const {
  const auto it = values_.find(key);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::optional<double> NodeConfigFile::number(const std::string& key, double min, double max) const {
  const auto t = text(key);
  if (!t) return std::nullopt;
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(*t, &used);
  } catch (const std::exception&) {
    fail(key, "not a number");
  }
  if (used != t->size() || !std::isfinite(v)) fail(key, "not a finite number");
  if (v < min || v > max) {
    std::ostringstream os;
    os << "out of range [" << min << ", " << max << "]";
    fail(key, os.str());
  }
  return v;
}

std::optional<std::int64_t> NodeConfigFile::integer(const std::string& key, std::int64_t min,
                                                    std::int64_t max) const {
  const auto t = text(key);
  if (!t) return std::nullopt;
  std::size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(*t, &used);
  } catch (const std::exception&) {
    fail(key, "not an integer");
  }
  if (used != t->size()) fail(key, "not an integer");
  if (v < min || v > max) fail(key, "out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  return static_cast<std::int64_t>(v);
}

std::optional<bool> NodeConfigFile::boolean(const std::string& key) const {
  const auto t = text(key);
  if (!t) return std::nullopt;
  if (*t == "true" || *t == "1" || *t == "yes" || *t == "on") return true;
  if (*t == "false" || *t == "0" || *t == "no" || *t == "off") return false;
  fail(key, "not a boolean (true/false)");
}

std::optional<std::vector<int>> NodeConfigFile::int_list(const std::string& key) const {
  const auto t = text(key);
  if (!t) return std::nullopt;
  std::vector<int> out;
  std::stringstream ss(*t);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      const int v = std::stoi(item, &used);
      if (used != item.size() || v < 0) fail(key, "not a list of CPU numbers");
      out.push_back(v);
    } catch (const ConfigError&) {
      throw;
    } catch (const std::exception&) {
      fail(key, "not a list of CPU numbers");
    }
  }
  return out;
}

void NodeConfigFile::check_known(const std::set<std::string>& known) const {
  for (const auto& [k, v] : values_) {
    if (known.count(k) != 0) continue;
    std::string list;
    for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
    throw ConfigError(path_ + ": key '" + k + "': unknown key (known: " + list + ")");
  }
}

const std::set<std::string>& common_config_keys() {
  static const std::set<std::string> keys{"node_name",   "domain",          "partition",
                                          "dds_profile", "can_uri",         "once",
                                          "status_period_s", "plan_wait_s", "realtime.fifo_priority",
                                          "realtime.cpus", "realtime.lock_memory", "security_dir"};
  return keys;
}

void add_common_options(CLI::App& app, NodeCommonOptions& o) {
  app.set_version_flag("--version", o.host.version.empty() ? std::string("finhil") : o.host.version);
  app.add_option("--config", o.config_file, "node config file (YAML, config/nodes/*.yaml)");
  app.add_option("--node-name", o.host.node_name, "NodeStatus key (< 255 characters)");
  app.add_option("--domain", o.host.dds.domain_id, "DDS domain id 0..232 (default: env FINHIL_DDS_DOMAIN, else 42)");
  app.add_option("--partition", o.host.dds.partition, "DDS partition (default: env FINHIL_DDS_PARTITION, else finhil)");
  app.add_option("--dds-profile", o.host.dds.profile_file,
                 "Fast DDS XML profile (default: env FINHIL_DDS_PROFILE, else config/dds/localhost.xml)");
  app.add_option("--security", o.host.dds.security_dir,
                 "DDS-Security directory (finhil security init DIR): config/dds/secure.xml with this node's identity");
  app.add_option("--can", o.can_uri, "CAN bus URI overriding the plan's can_uri (udp://…, socketcan:can0, inproc://…)");
  app.add_flag("--once", o.host.once, "exit after one run (0 completed, 1 failed/aborted, 2 rejected)");
  app.add_option("--realtime-fifo", o.fifo_priority, "SCHED_FIFO priority 1..99 of the cycle thread (0 = off)");
  app.add_option("--cpus", o.cpus, "pin the cycle thread to these CPUs")->delimiter(',');
  app.add_flag("--mlock", o.lock_memory, "mlockall() during real-time runs");
  app.add_option("--status-period-s", o.status_period_s, "NodeStatus period [s] (<= 0.5, the offered deadline)");
}

void finish_common_options(const CLI::App& app, NodeCommonOptions& o, msg::NodeRole role,
                           const std::string& default_name, const std::string& version,
                           const std::set<std::string>& node_keys) {
  o.host.role = role;
  o.host.version = version;
  if (!o.config_file.empty()) {
    o.file = NodeConfigFile(o.config_file);
    std::set<std::string> known = common_config_keys();
    known.insert(node_keys.begin(), node_keys.end());
    o.file.check_known(known);
  }
  const auto given = [&](const char* flag) { return app.count(flag) != 0; };
  const NodeConfigFile& f = o.file;
  if (!given("--node-name")) {
    if (auto v = f.text("node_name")) o.host.node_name = *v;
  }
  if (o.host.node_name.empty()) o.host.node_name = default_name;
  if (o.host.node_name.size() > detail::kMaxNodeNameLength)
    throw ConfigError("node_name: '" + o.host.node_name + "' is " + std::to_string(o.host.node_name.size()) +
                      " bytes, at most " + std::to_string(detail::kMaxNodeNameLength) +
                      " allowed (the NodeStatus key is string<11> in idl/finhil.idl)");
  if (!given("--domain")) {
    if (auto v = f.integer("domain", 0, 232)) o.host.dds.domain_id = static_cast<int>(*v);
  } else if (o.host.dds.domain_id < 0 || o.host.dds.domain_id > 232) {
    throw ConfigError("--domain: value " + std::to_string(o.host.dds.domain_id) + " out of range [0, 232]");
  }
  if (!given("--partition")) {
    if (auto v = f.text("partition")) o.host.dds.partition = *v;
  }
  if (!given("--dds-profile")) {
    if (auto v = f.text("dds_profile")) o.host.dds.profile_file = *v;
  }
  if (!given("--security")) {
    if (auto v = f.text("security_dir")) o.host.dds.security_dir = *v;
  }
  if (!o.host.dds.security_dir.empty()) {  // the identity of the node's role in the security directory
    o.host.dds.security_role = role == msg::ROLE_PLANT ? "plant" : role == msg::ROLE_CONTROLLER ? "controller"
                                                                                                : "load_rig";
  }
  if (!given("--can")) {
    if (auto v = f.text("can_uri")) o.can_uri = *v;
  }
  if (!given("--once")) {
    if (auto v = f.boolean("once")) o.host.once = *v;
  }
  if (!given("--realtime-fifo")) {
    if (auto v = f.integer("realtime.fifo_priority", 0, 99)) o.fifo_priority = static_cast<int>(*v);
  } else if (o.fifo_priority < 0 || o.fifo_priority > 99) {
    throw ConfigError("--realtime-fifo: value " + std::to_string(o.fifo_priority) + " out of range [0, 99]");
  }
  if (!given("--cpus")) {
    if (auto v = f.int_list("realtime.cpus")) o.cpus = *v;
  }
  if (!given("--mlock")) {
    if (auto v = f.boolean("realtime.lock_memory")) o.lock_memory = *v;
  }
  if (!given("--status-period-s")) {
    if (auto v = f.number("status_period_s", 0.01, 0.5)) o.status_period_s = *v;
  } else if (!(o.status_period_s >= 0.01 && o.status_period_s <= 0.5)) {
    throw ConfigError("--status-period-s: value out of range [0.01, 0.5] (the status deadline is 500 ms)");
  }
  if (auto v = f.number("plan_wait_s", 0.0, 600.0)) o.host.plan_wait = std::chrono::milliseconds(std::lround(*v * 1e3));
  o.host.status_period = std::chrono::milliseconds(std::lround(o.status_period_s * 1e3));
  o.host.dds.name = o.host.node_name;
}

int node_main(CLI::App& app, NodeCommonOptions& o, int argc, char** argv, msg::NodeRole role,
              const std::string& default_name, const std::set<std::string>& node_keys,
              const std::atomic<bool>& stop, const BehaviourFactory& make) {
  const std::string prog = app.get_name().empty() ? default_name : app.get_name();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    finish_common_options(app, o, role, default_name, o.host.version, node_keys);
    if (const std::string pw = watch_parent_process(); !pw.empty())
      std::fprintf(stderr, "%s: parent watch: %s\n", o.host.node_name.c_str(), pw.c_str());
    NodeHost host(o.host);
    std::unique_ptr<NodeBehaviour> behaviour = make(host.participant(), o);
    std::fprintf(stderr, "%s: ready (domain %d, partition '%s', profile %s%s%s)\n", o.host.node_name.c_str(),
                 host.participant().domain_id(), host.participant().partition().c_str(),
                 host.participant().profile_file().c_str(),
                 host.participant().secure() ? ", DDS-Security as " : "",
                 host.participant().security_role().c_str());
    const int code = host.serve(*behaviour, stop);
    behaviour.reset();
    return code;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: config error: %s\n", prog.c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", prog.c_str(), e.what());
    return 2;
  }
}

}  // namespace finhil::dds
