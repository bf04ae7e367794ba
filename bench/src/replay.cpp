// `finhil replay RUN_DIR --controller`: the recorded can.log frames into a fresh controller built by the
// controller node's own code (controller_cycle.hpp), every AMP_CMD compared bit for bit (docs/records.md §Replay).
#include "finhil/bench/replay.hpp"

#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include <controller_cycle.hpp>
#include <safety_gate.hpp>

#include "finhil/bench/plan_msg.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/dds/node_cli.hpp"
#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "finhil/hil_io/codec.hpp"
#include "replay_records.hpp"

namespace fs = std::filesystem;

namespace finhil::bench {

namespace cn = finhil::controller_node;
using hil_io::CanFrame;

NodeArgs node_args_from_log(const fs::path& log) {
  std::ifstream in(log);
  if (!in) return NodeArgs{};  // no node log kept with the records: the node's defaults
  std::string line;
  std::getline(in, line);
  const std::string prefix = "# finhil bench: started ";
  NodeArgs a;
  // A long-lived node serves several runs: only the log of the run it was started for has its command line.
  if (line.rfind(prefix, 0) != 0) return a;
  a.from_log = true;
  std::istringstream words(line.substr(prefix.size()));
  std::vector<std::string> w;
  for (std::string s; words >> s;) w.push_back(s);
  if (w.size() >= 2 && w[w.size() - 2] == "(pid") w.resize(w.size() - 2);
  const auto value = [&](std::size_t& i) -> const std::string& {
    if (i + 1 >= w.size()) throw std::runtime_error(log.string() + ":1: option '" + w[i] + "' without a value");
    return w[++i];
  };
  for (std::size_t i = 1; i < w.size(); ++i) {
    const std::string& o = w[i];
    if (o == "--domain" || o == "--partition" || o == "--node-name" || o == "--dds-profile" || o == "--security" ||
        o == "--security-role") {
      (void)value(i);  // the slot's own
      continue;
    }
    if (o == "--once") continue;
    if (o == "--pot-source") {
      const std::string& v = value(i);
      if (v != "counts" && v != "angle")
        throw std::runtime_error(log.string() + ":1: --pot-source '" + v + "': must be counts or angle");
      a.pot_from_counts = v == "counts";
      a.extra.insert(a.extra.end(), {o, v});
    } else if (o == "--safety") {
      a.safety_kv = value(i);
      a.extra.insert(a.extra.end(), {o, a.safety_kv});
    } else if (o == "--safety-sensors") {
      const std::string& v = value(i);
      a.safety_sensors_from_card = v != "declared";
      a.extra.insert(a.extra.end(), {o, v});
    } else if (o == "--config") {
      const std::string& v = value(i);
      try {
        const dds::NodeConfigFile f(v);
        if (auto p = f.text("controller.pot_source")) a.pot_from_counts = *p != "angle";
      } catch (const std::exception& e) {
        throw std::runtime_error(log.string() + ":1: --config: " + e.what());
      }
      a.extra.insert(a.extra.end(), {o, v});
    } else {
      a.extra.push_back(o);
    }
  }
  return a;
}

namespace {

/// The run's plan with the --param overrides, as the bench published it to the nodes.
msg::Plan plan_for_replay(const RunRecord& rec, const ControllerReplayOptions& o) {
  RunSpec spec = rec.spec;
  auto& params = spec.plan.controller.params;
  for (const auto& [k, v] : o.params) {
    bool found = false;
    for (auto& kv : params)
      if (kv.key == k) {
        kv.value = v;
        found = true;
      }
    if (!found) params.push_back(KeyValue{k, v});
  }
  std::sort(params.begin(), params.end(), [](const KeyValue& a, const KeyValue& b) { return a.key < b.key; });
  return to_msg(spec.plan);
}

/// Keys of design.json that describe how the design was computed this time, not the design: the proof's wall
/// time and whether the process's proof cache already held it.
/// A bus that keeps what is sent: the node's closing frames (SafetyGate::send_disable) without a socket.
class CaptureBus final : public hil_io::Bus {
 public:
  CaptureBus() : Bus("capture://replay") { sent.reserve(8); }
  void open() override {}
  void close() noexcept override {}
  [[nodiscard]] bool is_open() const noexcept override { return true; }
  hil_io::SendResult send(const CanFrame& f) noexcept override {
    if (sent.size() == sent.capacity()) return hil_io::SendResult::kError;  // no allocation in a noexcept path
    sent.push_back(f);
    return hil_io::SendResult::kOk;
  }
  std::vector<CanFrame> sent;
};

bool volatile_design_key(const std::string& k) { return k == "compute_s" || k == "cache"; }

/// The first JSON pointer where a and b differ (volatile keys skipped), "" when equal.
std::string first_json_diff(const nlohmann::json& a, const nlohmann::json& b, const std::string& at) {
  if (a.type() != b.type()) return at.empty() ? "/" : at;
  if (a.is_object()) {
    for (const auto& [k, v] : a.items()) {
      if (volatile_design_key(k)) continue;
      if (!b.contains(k)) return at + "/" + k;
      if (auto d = first_json_diff(v, b[k], at + "/" + k); !d.empty()) return d;
    }
    for (const auto& [k, v] : b.items())
      if (!volatile_design_key(k) && !a.contains(k)) return at + "/" + k;
    return {};
  }
  if (a.is_array()) {
    if (a.size() != b.size()) return at;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (auto d = first_json_diff(a[i], b[i], at + "/" + std::to_string(i)); !d.empty()) return d;
    return {};
  }
  return a == b ? std::string() : (at.empty() ? "/" : at);
}

std::string design_diff(const std::string& rebuilt, const std::string& recorded) {
  try {
    return first_json_diff(nlohmann::json::parse(rebuilt), nlohmann::json::parse(recorded), "");
  } catch (const std::exception&) {
    return rebuilt == recorded ? std::string() : "/";
  }
}

/// Compares one replayed frame with the recorded one (nullptr: none recorded); keeps the first difference.
bool compare_frame(std::optional<AmpDiff>& first, std::uint64_t tick, const CanFrame* recorded,
                   const CanFrame& replayed) {
  if (recorded != nullptr && *recorded == replayed) return true;
  if (!first) {
    AmpDiff d;
    d.tick = tick;
    d.recorded_present = recorded != nullptr;
    if (recorded != nullptr) d.recorded = *recorded;
    d.replayed = replayed;
    first = d;
  }
  return false;
}

/// The controller node's lockstep loop (rt::PeriodicLoop + SyncTickSource) on recorded frames: the node's
/// acceptance filters, a tick is SYNC(k), older ticks are stale, the run ends after tick N − 1 or N cycles; the
/// answer of tick k is compared with the next AMP_CMD recorded, the closing frames with those after the last.
class LockstepReplay {
 public:
  LockstepReplay(cn::ControllerSetup& s, cn::SafetyGate& gate, const NodeArgs& args, ControllerReplayResult& res)
      : s_(s), gate_(gate), res_(res), in_(s, args.pot_from_counts), filters_(input_filters(s)) {
    in_.gate = &gate;
    if (!args.safety_sensors_from_card) in_.declared = &gate.supervisor().config();  // as the node: declared sensors
  }

  /// One can.log frame, in the log's order.
  void feed(const CanFrame& f) {
    ++res_.can_log_frames;
    if (!f.extended && !f.error && f.id == hil_io::can_id::kAmplifierCommand) {
      if (done_ && !pending_) closing_recorded_.push_back(f);
      settle(&f);
      return;
    }
    if (done_ || !hil_io::filters_accept(filters_, f)) return;  // the node stops reading after its last tick
    in_.on_frame(f, 0);
    if (!in_.sync_seen) return;
    in_.sync_seen = false;
    const std::uint64_t k = in_.sync_tick;
    if (started_ && k < next_tick_) return;  // stale tick
    started_ = true;
    next_tick_ = k + 1;
    settle(nullptr);  // a tick before it went unanswered on the bus
    pending_ = cn::control_cycle(in_, gate_, amp_counter_, k, static_cast<std::uint16_t>(k & 0xFFFFU)).frame;
    pending_tick_ = k;
    ++cycles_;
    done_ = k + 1 >= s_.N || cycles_ >= s_.N;
  }

  /// After the last frame: the last answer, and the run's end — the node leaves the actuator Disabled with a
  /// few Amp_Enable = 0 frames.
  void finish() {
    settle(nullptr);
    if (!done_) return;
    CaptureBus closing;
    gate_.send_disable(closing, amp_counter_, in_.pot_tick);
    res_.closing_compared = closing.sent.size();
    for (std::size_t i = 0; i < closing.sent.size(); ++i)
      if (compare_frame(res_.closing_diff, in_.pot_tick, i < closing_recorded_.size() ? &closing_recorded_[i] : nullptr,
                        closing.sent[i]))
        ++res_.closing_identical;
  }

 private:
  void settle(const CanFrame* recorded) {
    if (!pending_) return;
    ++res_.ticks_compared;
    if (compare_frame(res_.first_diff, pending_tick_, recorded, *pending_)) ++res_.identical;
    pending_.reset();
  }

  cn::ControllerSetup& s_;
  cn::SafetyGate& gate_;
  ControllerReplayResult& res_;
  cn::CycleInputs in_;
  std::vector<hil_io::IdFilter> filters_;
  hil_io::AliveCounter amp_counter_{};
  std::optional<CanFrame> pending_;        // the replayed answer waiting for its recorded AMP_CMD
  std::vector<CanFrame> closing_recorded_;  // AMP_CMDs after the last tick's answer
  std::uint64_t pending_tick_ = 0, cycles_ = 0, next_tick_ = 0;
  bool started_ = false, done_ = false;
};

}  // namespace

ControllerReplayResult replay_controller(const fs::path& run_dir, const ControllerReplayOptions& options) {
  ControllerReplayResult res;
  RunRecord rec;
  if (auto err = load_run_record(run_dir, rec); !err.empty()) {
    res.error = err;
    return res;
  }
  res.controller = rec.spec.plan.controller.name;
  if (auto err = replayable(rec, run_dir); !err.empty()) {
    res.error = err;
    return res;
  }
  NodeArgs args;
  std::unique_ptr<cn::ControllerSetup> setup;
  try {
    args = node_args_from_log(run_dir / "logs" / "controller.log");
    setup = std::make_unique<cn::ControllerSetup>(cn::build_setup(plan_for_replay(rec, options), rec.spec.plan.can_uri));
  } catch (const std::exception& e) {
    res.error = (run_dir / "plan.json").string() + ": the controller node would refuse this plan: " + e.what();
    if (std::string(e.what()).find("controller.log") != std::string::npos) res.error = e.what();
    return res;
  }
  res.design_diff = design_diff(setup->design_json, rec.design_json);
  res.node_options_from_log = args.from_log;
  res.period_s = setup->T;
  res.planned_ticks = setup->N;
  std::unique_ptr<cn::SafetyGate> gate;
  try {
    gate = std::make_unique<cn::SafetyGate>(
        cn::SafetyGate::resolve(args.safety_kv, args.safety_sensors_from_card, setup->card, setup->lockstep, setup->T,
                                setup->controller->uses_tachometer()),
        setup->lockstep, std::llround(setup->T * 1e9));
  } catch (const std::exception& e) {
    res.error = (run_dir / "logs" / "controller.log").string() + ": --safety: " + e.what();
    return res;
  }
  LockstepReplay replay(*setup, *gate, args, res);
  try {
    hil_io::CandumpLogReader log((run_dir / "can.log").string());
    while (auto r = log.next()) replay.feed(r->frame);
    replay.finish();
    if (log.malformed_lines() > 0) {
      res.error = (run_dir / "can.log").string() + ": " + std::to_string(log.malformed_lines()) + " malformed line(s)";
      return res;
    }
  } catch (const std::exception& e) {
    res.error = e.what();
    return res;
  }
  if (res.ticks_compared == 0) {
    res.error = (run_dir / "can.log").string() + ": no SYNC frame the controller would answer";
    return res;
  }
  res.exit = res.identical == res.ticks_compared && res.closing_identical == res.closing_compared
                 ? ReplayExit::kIdentical
                 : ReplayExit::kDiffers;
  return res;
}

namespace {

std::string describe(const CanFrame& f) {
  char text[160];
  (void)hil_io::format_can_frame(f, text, sizeof text);
  hil_io::AmplifierCommand a;
  char b[320];
  if (hil_io::decode(f, a) == hil_io::DecodeStatus::kOk)
    std::snprintf(b, sizeof b, "%s (u_c = %.3f V, enable %d, tick %u, counter %u)", text, a.u_c_V, a.enable ? 1 : 0,
                  static_cast<unsigned>(a.tick), static_cast<unsigned>(a.counter));
  else
    std::snprintf(b, sizeof b, "%s (not a valid AMP_CMD)", text);
  return b;
}

}  // namespace

void print(const ControllerReplayResult& r, const fs::path& run_dir, std::ostream& out) {
  if (r.exit == ReplayExit::kBadInput) {
    out << "finhil replay: " << r.error << "\n";
    return;
  }
  out << "finhil replay --controller " << run_dir.string() << ": controller " << r.controller << ", lockstep, T = "
      << r.period_s << " s, " << r.planned_ticks << " ticks planned, " << r.can_log_frames << " can.log frames\n";
  out << "  node options: "
      << (r.node_options_from_log ? "as in logs/controller.log's command line"
                                  : "the node's defaults (logs/controller.log of this run has no command line: the "
                                    "node was started for an earlier run)")
      << "\n  design: "
      << (r.design_diff.empty() ? std::string("identical to design.json (compute_s, cache excepted)")
                                : "differs from design.json at " + r.design_diff)
      << "\n";
  out << "  AMP_CMD: " << r.ticks_compared << " ticks compared, " << r.identical << " identical (bit for bit)\n";
  if (r.first_diff) {
    const AmpDiff& d = *r.first_diff;
    out << "  first differing tick: " << d.tick << " (t = " << static_cast<double>(d.tick) * r.period_s << " s)\n";
    out << "    recorded: " << (d.recorded_present ? describe(d.recorded) : std::string("(no AMP_CMD recorded)"))
        << "\n    replayed: " << describe(d.replayed) << "\n";
  }
  out << "  closing Amp_Enable = 0 frames: " << r.closing_compared << " compared, " << r.closing_identical
      << " identical\n";
  if (r.closing_diff) {
    const AmpDiff& d = *r.closing_diff;
    out << "  first differing closing frame:\n    recorded: "
        << (d.recorded_present ? describe(d.recorded) : std::string("(no AMP_CMD recorded)"))
        << "\n    replayed: " << describe(d.replayed) << "\n";
  }
  out << (r.exit == ReplayExit::kIdentical ? "identical\n" : "DIFFERS\n");
}

}  // namespace finhil::bench
