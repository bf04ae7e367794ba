// finhil::bench — loop latency and fault resets from a run's CAN log (see bus_timing.hpp).
#include "finhil/bench/bus_timing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <optional>
#include <stdexcept>
#include <utility>

#include <finhil/hil_io/candump_log.hpp>
#include <finhil/hil_io/codec.hpp>

namespace finhil::bench {

namespace {

// The flags of a Fault status, named as in the DBC.
std::string fault_text(const hil_io::ActuatorStatusFrame& s) {
  const hil_io::ActuatorFaults& f = s.faults;
  const std::pair<bool, const char*> flags[] = {
      {f.watchdog_tripped, "St_WatchdogTripped"}, {f.over_current, "St_OverCurrent"}, {f.safe_state, "St_SafeState"},
      {f.sensor_fault, "St_SensorFault"},         {f.end_stop_neg, "St_EndStopNeg"},   {f.end_stop_pos, "St_EndStopPos"},
      {f.e2e_error_seen, "St_E2eErrorSeen"}};
  std::string o;
  for (const auto& [on, name] : flags)
    if (on) o += (o.empty() ? "" : ", ") + std::string(name);
  const char* states[] = {"Boot", "Disabled", "Enabled", "Fault"};
  return std::string("St_State ") + states[static_cast<int>(s.state) & 3] + (o.empty() ? "" : " (" + o + ")");
}

// Nearest-rank percentile of sorted values.
double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(sorted.size()))) - 1;
  return sorted[std::min(i, sorted.size() - 1)];
}

class Analyser {
 public:
  void on_frame(const hil_io::CanFrame& f) {
    if (f.extended || f.error || f.remote) return;
    switch (f.id) {
      case hil_io::can_id::kAmplifierCommand: on_amp(f); break;
      case hil_io::can_id::kAppliedCommand: on_applied(f); break;
      case hil_io::can_id::kActuatorStatus: on_status(f); break;
      default: break;
    }
  }

  BusTiming finish() {
    BusTiming t;
    t.latency = lat_;
    std::sort(samples_ms_.begin(), samples_ms_.end());
    t.latency.p50_ms = percentile(samples_ms_, 0.50);
    t.latency.p99_ms = percentile(samples_ms_, 0.99);
    t.latency.max_ms = samples_ms_.empty() ? std::numeric_limits<double>::quiet_NaN() : samples_ms_.back();
    t.fault_resets = std::move(resets_);
    return t;
  }

 private:
  static std::uint32_t key(std::uint16_t tick, std::uint8_t counter) noexcept {
    return (static_cast<std::uint32_t>(tick) << 4U) | counter;
  }

  void on_amp(const hil_io::CanFrame& f) {
    hil_io::AmplifierCommand a;
    if (hil_io::decode(f, a) != hil_io::DecodeStatus::kOk) return;
    ++lat_.commands;
    pending_[key(a.tick, a.counter)] = f.timestamp_ns;  // a re-sent (tick, counter) starts over
    if (a.fault_reset && !a.enable) {
      if (!in_reset_ && have_status_ && status_.state == hil_io::ActuatorState::kFault) {
        in_reset_ = true;
        FaultReset r;
        r.t_ns = f.timestamp_ns;
        r.fault = fault_text(status_);
        resets_.push_back(r);
      }
      if (in_reset_) ++resets_.back().reset_frames;
    }
    if (a.enable && !resets_.empty() && std::isnan(resets_.back().enable_after_s))
      resets_.back().enable_after_s = static_cast<double>(f.timestamp_ns - resets_.back().t_ns) * 1e-9;
  }

  void on_applied(const hil_io::CanFrame& f) {
    hil_io::AppliedCommandFrame e;
    if (hil_io::decode(f, e) != hil_io::DecodeStatus::kOk) return;
    ++lat_.echo_frames;
    if (!e.valid) return;
    const auto it = pending_.find(key(e.cmd_tick, e.cmd_counter));
    if (it == pending_.end()) return;  // echoed before, or a command the listener did not see
    const std::int64_t age_ns = std::llround(e.age_s * 1e9);
    samples_ms_.push_back(static_cast<double>(f.timestamp_ns - age_ns - it->second) * 1e-6);
    ++lat_.echoed;
    pending_.erase(it);
  }

  void on_status(const hil_io::CanFrame& f) {
    hil_io::ActuatorStatusFrame s;
    if (hil_io::decode(f, s) != hil_io::DecodeStatus::kOk) return;
    status_ = s;
    have_status_ = true;
    if (in_reset_ && s.state != hil_io::ActuatorState::kFault) {
      in_reset_ = false;
      if (s.state == hil_io::ActuatorState::kDisabled)
        resets_.back().disabled_after_ms = static_cast<double>(f.timestamp_ns - resets_.back().t_ns) * 1e-6;
    }
  }

  LoopLatency lat_;
  std::vector<double> samples_ms_;
  std::map<std::uint32_t, std::int64_t> pending_;  // (Amp_Tick, Amp_Counter) → bus stamp, not yet echoed
  hil_io::ActuatorStatusFrame status_{};
  bool have_status_ = false, in_reset_ = false;
  std::vector<FaultReset> resets_;
};

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string utc_text(std::int64_t t_ns) {
  const std::time_t s = static_cast<std::time_t>(t_ns / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char b[64];
  std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>((t_ns / 1'000'000) % 1000));
  return b;
}

}  // namespace

BusTiming bus_timing(const std::vector<hil_io::CanFrame>& frames) {
  Analyser a;
  for (const auto& f : frames) a.on_frame(f);
  return a.finish();
}

BusTiming bus_timing_from_can_log(const std::filesystem::path& can_log) {
  Analyser a;
  hil_io::CandumpLogReader rd(can_log.string());
  while (auto rec = rd.next()) a.on_frame(rec->frame);
  return a.finish();
}

nlohmann::json loop_latency_json(const LoopLatency& l) {
  return nlohmann::json{{"commands", l.commands},       {"echo_frames", l.echo_frames}, {"echoed", l.echoed},
                        {"p50_ms", num(l.p50_ms)},      {"p99_ms", num(l.p99_ms)},      {"max_ms", num(l.max_ms)},
                        {"source", l.echo_frames > 0 ? "ACT_APPLIED echo: bus stamp - Ap_Age - AMP_CMD bus stamp"
                                                     : "not measured: no ACT_APPLIED frame on the bus"}};
}

nlohmann::json fault_resets_json(const std::vector<FaultReset>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& r : v)
    a.push_back(nlohmann::json{{"at", utc_text(r.t_ns)},
                               {"fault", r.fault},
                               {"reset_frames", r.reset_frames},
                               {"disabled_after_ms", num(r.disabled_after_ms)},
                               {"enable_after_s", num(r.enable_after_s)}});
  return a;
}

}  // namespace finhil::bench
