// finhil-controller — the controller under test as a long-lived DDS node (docs/nodes.md).
#include <finhil/dds/node_cli.hpp>
#include <finhil/hil_io/interlocks.hpp>
#include <finhil/hil_io/rt/process.hpp>

#include "controller_node.hpp"

int main(int argc, char** argv) {
  namespace dds = finhil::dds;
  namespace cn = finhil::controller_node;
  CLI::App app{"finhil-controller: the controller under test (CAN: SYNC/pot/[tach] in, amplifier out; "
               "DDS: plan and run control in; design, telemetry, status and result out)",
               "finhil-controller"};
  dds::NodeCommonOptions common;
  common.host.version = std::string("finhil-controller ") + FINHIL_VERSION;
  dds::add_common_options(app, common);
  std::string pot_source;
  app.add_option("--pot-source", pot_source, "counts (the card's ADC calibration, default) or angle (the frame's)");
  // the actuator profile's safety limits (set by `finhil bench run --actuator PROFILE`)
  std::string safety_kv, safety_sensors = "card";
  app.add_option("--safety", safety_kv, "safety interlock limits, key=value,... (hil_io::to_kv; docs/actuator-contract.md)");
  app.add_option("--safety-sensors", safety_sensors, "card (sensor ranges from the plant card, default) or declared (from --safety)");
  bool no_rt_defaults = false;
  app.add_flag("--no-realtime-defaults", no_rt_defaults,
               "real-time runs: do not request SCHED_FIFO 80 + mlockall by default (--realtime-fifo/--mlock still apply)");
  const std::atomic<bool>& stop = finhil::hil_io::rt::install_stop_signal_handlers();
  return dds::node_main(
      app, common, argc, argv, finhil::msg::ROLE_CONTROLLER, "controller", cn::controller_config_keys(), stop,
      [&](dds::Participant& p, const dds::NodeCommonOptions& c) -> std::unique_ptr<dds::NodeBehaviour> {
        cn::ControllerNodeOptions o = cn::controller_options_from(c.file);
        if (app.count("--pot-source") != 0) {
          if (pot_source != "counts" && pot_source != "angle")
            throw dds::ConfigError("--pot-source: value '" + pot_source + "': must be counts or angle");
          o.pot_from_counts = pot_source == "counts";
        }
        if (safety_sensors != "card" && safety_sensors != "declared")
          throw dds::ConfigError("--safety-sensors: value '" + safety_sensors + "': must be card or declared");
        finhil::hil_io::SafetyConfig probe;
        if (const std::string err = finhil::hil_io::parse_kv(safety_kv, probe); !err.empty())
          throw dds::ConfigError("--safety: " + err);
        o.safety_kv = safety_kv;
        o.safety_sensors_from_card = safety_sensors == "card";
        if (no_rt_defaults) o.realtime_defaults = false;
        return std::make_unique<cn::ControllerNode>(p, c, o);
      });
}
