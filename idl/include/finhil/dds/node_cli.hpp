#pragma once
// finhil::dds — the command line and config file every finhil node shares (docs/nodes.md).
//
//   node --config FILE [--node-name N] [--domain D] [--partition P] [--dds-profile FILE] [--security DIR] [--can URI]
//        [--once] [--realtime-fifo PRIO] [--cpus 1,2] [--mlock] [--status-period-s S] [node flags …]
//
// The config file is YAML; nested maps are flattened with dots ("realtime.fifo_priority"). A flag given on
// the command line wins over the file. Every problem (unknown key, unparsable or out-of-range value, missing
// file) is a ConfigError whose message names the file (or "--flag") and the key; nodes exit with code 2.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include <finhil/dds/node_host.hpp>

namespace finhil::dds {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Flat view of a node config file: dotted key → scalar text. Typed getters throw ConfigError naming the
/// file, key and value.
class NodeConfigFile {
 public:
  NodeConfigFile() = default;
  /// Loads and flattens `path` (throws ConfigError on a missing file, YAML error or a non-scalar leaf).
  explicit NodeConfigFile(const std::string& path);
  [[nodiscard]] bool has(const std::string& key) const { return values_.count(key) != 0; }
  [[nodiscard]] std::optional<std::string> text(const std::string& key) const;
  [[nodiscard]] std::optional<double> number(const std::string& key, double min, double max) const;
  [[nodiscard]] std::optional<std::int64_t> integer(const std::string& key, std::int64_t min, std::int64_t max) const;
  [[nodiscard]] std::optional<bool> boolean(const std::string& key) const;
  [[nodiscard]] std::optional<std::vector<int>> int_list(const std::string& key) const;
  /// Throws ConfigError for the first key not in `known` (the message lists the known keys).
  void check_known(const std::set<std::string>& known) const;
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] const std::map<std::string, std::string>& values() const noexcept { return values_; }

 private:
  [[noreturn]] void fail(const std::string& key, const std::string& why) const;
  std::string path_;
  std::map<std::string, std::string> values_;
};

/// Options every node has.
struct NodeCommonOptions {
  NodeHostConfig host;
  std::string config_file;
  std::string can_uri;                ///< overrides plan.can_uri ("" = use the plan's)
  int fifo_priority = 0;              ///< 1..99: SCHED_FIFO for the cycle thread (warning fallback)
  std::vector<int> cpus;              ///< pin the cycle thread
  bool lock_memory = false;           ///< mlockall during real-time runs
  double status_period_s = 0.1;
  NodeConfigFile file;                ///< the loaded config file (node-specific keys read from it)
};

/// The common config-file keys (node-specific keys are added by the node).
[[nodiscard]] const std::set<std::string>& common_config_keys();

/// Registers the common flags on `app` (bound to `o`). `default_name` is the node name when none is given.
void add_common_options(CLI::App& app, NodeCommonOptions& o);
/// After app.parse(): loads --config, fills every common option not given as a flag from the file,
/// validates ranges, rejects unknown keys (common + node_keys). Throws ConfigError.
void finish_common_options(const CLI::App& app, NodeCommonOptions& o, msg::NodeRole role,
                           const std::string& default_name, const std::string& version,
                           const std::set<std::string>& node_keys);

/// Builds the node's behaviour once the host (participant) exists; reads node-specific options from
/// `o.file` / flags. Throw ConfigError for bad options (exit 2).
using BehaviourFactory = std::function<std::unique_ptr<NodeBehaviour>(Participant&, const NodeCommonOptions&)>;

/// The whole `main` of a node: parse `app` (common + node flags already added), finish the common
/// options, create the NodeHost, build the behaviour, serve until `stop`. Returns the exit code:
/// 0/1/2 per docs/run-protocol.md; --help/--version → 0; bad flags or config → 2 (message names the field).
int node_main(CLI::App& app, NodeCommonOptions& o, int argc, char** argv, msg::NodeRole role,
              const std::string& default_name, const std::set<std::string>& node_keys,
              const std::atomic<bool>& stop, const BehaviourFactory& make);

}  // namespace finhil::dds
