// finhil-plant — the plant emulator node: a long-lived DDS server that runs plans (docs/nodes.md).
#include <finhil/dds/node_cli.hpp>
#include <finhil/hil_io/rt/process.hpp>

#include "plant_node.hpp"

int main(int argc, char** argv) {
  namespace dds = finhil::dds;
  namespace pn = finhil::plant_node;
  CLI::App app{"finhil-plant: fin-actuator plant emulator node (CAN: pot/tach/status out, amplifier in; "
               "DDS: plan and run control in; truth, status and result out)",
               "finhil-plant"};
  dds::NodeCommonOptions common;
  common.host.version = std::string("finhil-plant ") + FINHIL_VERSION;
  dds::add_common_options(app, common);
  pn::PlantNodeOptions flags;
  app.add_option("--watchdog-s", flags.watchdog_s, "amplifier watchdog [s] when the plan's watchdog_s is 0 (0.02)");
  app.add_option("--over-current-a", flags.over_current_A, "over-current limit [A] (60)");
  bool no_rt_defaults = false;
  app.add_flag("--no-realtime-defaults", no_rt_defaults,
               "real-time runs: do not request SCHED_FIFO 80 + mlockall by default (--realtime-fifo/--mlock still apply)");
  const std::atomic<bool>& stop = finhil::hil_io::rt::install_stop_signal_handlers();
  return dds::node_main(
      app, common, argc, argv, finhil::msg::ROLE_PLANT, "plant", pn::plant_config_keys(), stop,
      [&](dds::Participant& p, const dds::NodeCommonOptions& c) -> std::unique_ptr<dds::NodeBehaviour> {
        pn::PlantNodeOptions o = pn::plant_options_from(c.file);
        if (app.count("--watchdog-s") != 0) {
          if (!(flags.watchdog_s >= 1e-4 && flags.watchdog_s <= 10.0))
            throw dds::ConfigError("--watchdog-s: value out of range [0.0001, 10]");
          o.watchdog_s = flags.watchdog_s;
        }
        if (app.count("--over-current-a") != 0) {
          if (!(flags.over_current_A > 0.0 && flags.over_current_A <= 1000.0))
            throw dds::ConfigError("--over-current-a: value out of range (0, 1000]");
          o.over_current_A = flags.over_current_A;
        }
        if (no_rt_defaults) o.realtime_defaults = false;
        return std::make_unique<pn::PlantNode>(p, c, o);
      });
}
