// The bench's passive CAN listener → candump log (docs/records.md can.log).
#include "finhil/bench/can_recorder.hpp"

#include <unistd.h>

#include <cinttypes>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <system_error>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_emulation.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/frames.hpp"
#include "finhil/reports/atomic_file.hpp"

namespace fs = std::filesystem;

namespace finhil::bench {

BusStats bus_stats(const std::vector<FrameStamp>& frames, bool lockstep, double duration_s, double period_s,
                   double bitrate_bps) {
  BusStats s;
  s.bitrate_bps = bitrate_bps;
  s.frames = frames.size();
  for (const auto& f : frames) {
    s.bits += f.bits;
    if (f.sync) ++s.sync_frames;
  }
  // The mean over the time the traffic was recorded: in real time the listener also records the pre-run window
  // (ARM → START → tick 0), so the span of the frames' timestamps, if longer than the run, is the denominator.
  double span_s = duration_s;
  if (!lockstep && frames.size() >= 2)
    span_s = std::max(span_s, static_cast<double>(frames.back().t_ns - frames.front().t_ns) * 1e-9);
  if (span_s > 0.0) {
    s.load_percent = 100.0 * static_cast<double>(s.bits) / (span_s * bitrate_bps);
    s.frames_per_s = static_cast<double>(s.frames) / span_s;
  }
  // Windows of 100 ms of bus time.
  if (lockstep && period_s > 0.0) {
    const auto window_ticks = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(0.1 / period_s + 0.5));
    const double window_s = static_cast<double>(window_ticks) * period_s;
    std::uint64_t ticks = 0, bits = 0;
    for (const auto& f : frames) {
      if (f.sync) {
        if (ticks == window_ticks) {
          s.load_percent_max = std::max(s.load_percent_max, 100.0 * static_cast<double>(bits) / (window_s * bitrate_bps));
          ticks = 0;
          bits = 0;
        }
        ++ticks;
      }
      bits += f.bits;
    }
    if (ticks > 0) {  // last (possibly partial) window: normalise by its own length
      const double w = static_cast<double>(ticks) * period_s;
      s.load_percent_max = std::max(s.load_percent_max, 100.0 * static_cast<double>(bits) / (w * bitrate_bps));
    }
  } else if (!frames.empty()) {
    constexpr std::int64_t kWindowNs = 100'000'000;
    std::int64_t start = frames.front().t_ns;
    std::uint64_t bits = 0;
    for (const auto& f : frames) {
      if (f.t_ns - start >= kWindowNs) {
        s.load_percent_max = std::max(s.load_percent_max, 100.0 * static_cast<double>(bits) / (0.1 * bitrate_bps));
        start = f.t_ns;
        bits = 0;
      }
      bits += f.bits;
    }
    s.load_percent_max = std::max(s.load_percent_max, 100.0 * static_cast<double>(bits) / (0.1 * bitrate_bps));
  }
  return s;
}

namespace {

/// The tick a frame carries (SYNC: 32 bits; POT, TACH, ACT_STATUS, FIN_CMD, AMP_CMD: 16 bits, unwrapped
/// against `last`), or nullopt for frames without one (heartbeats) or that do not decode.
std::optional<std::int64_t> frame_tick(const hil_io::CanFrame& f, std::int64_t last) noexcept {
  if (f.extended || f.error || f.remote) return std::nullopt;
  const auto unwrap = [last](std::uint16_t t16) -> std::int64_t {
    if (last < 0) return t16;
    const auto d = static_cast<std::int16_t>(static_cast<std::uint16_t>(t16 - static_cast<std::uint16_t>(last & 0xFFFF)));
    return last + d;
  };
  const auto tick16 = [&](auto frame) -> std::optional<std::int64_t> {
    if (hil_io::decode(f, frame) != hil_io::DecodeStatus::kOk) return std::nullopt;
    return unwrap(frame.tick);
  };
  switch (f.id) {
    case hil_io::can_id::kSync: {
      hil_io::SyncFrame s;
      if (hil_io::decode(f, s) != hil_io::DecodeStatus::kOk) return std::nullopt;
      return static_cast<std::int64_t>(s.tick);
    }
    case hil_io::can_id::kPotentiometer: return tick16(hil_io::PotentiometerFrame{});
    case hil_io::can_id::kTachometer: return tick16(hil_io::TachometerFrame{});
    case hil_io::can_id::kActuatorStatus: return tick16(hil_io::ActuatorStatusFrame{});
    case hil_io::can_id::kFinCommand: return tick16(hil_io::FinCommandFrame{});
    case hil_io::can_id::kAmplifierCommand: return tick16(hil_io::AmplifierCommand{});
    default: return std::nullopt;
  }
}

// One candump line `(sec.usec) IFACE FRAME` appended to `out` (false: the frame does not format or the write
// failed; the file keeps the error).
bool append_line(reports::AtomicFile& out, const hil_io::CanFrame& f, const char* iface) noexcept {
  char frame[160];
  if (hil_io::format_can_frame(f, frame, sizeof frame) == 0) return false;
  const std::int64_t t = f.timestamp_ns < 0 ? 0 : f.timestamp_ns;
  char line[224];
  const int n = std::snprintf(line, sizeof line, "(%010" PRId64 ".%06" PRId64 ") %s %s\n",
                              static_cast<std::int64_t>(t / 1000000000), static_cast<std::int64_t>((t % 1000000000) / 1000),
                              iface, frame);
  if (n <= 0 || static_cast<std::size_t>(n) >= sizeof line) return false;
  return out.write(std::string_view(line, static_cast<std::size_t>(n)));
}

constexpr const char* kIface = "vcan0";

}  // namespace

std::uint64_t write_simulated_time_log(const fs::path& wall_log, const fs::path& out, double period_s) {
  hil_io::CandumpLogReader in(wall_log.string());
  reports::AtomicFile w(out);
  std::int64_t last_tick = -1, sim_ns = 0, epoch_ns = 0;
  std::uint64_t n = 0;
  std::string iface;
  while (auto rec = in.next()) {
    hil_io::CanFrame f = rec->frame;
    if (n == 0) {
      iface = rec->interface_name;
      constexpr std::int64_t kSecond = 1'000'000'000;
      epoch_ns = f.timestamp_ns > 0 ? f.timestamp_ns / kSecond * kSecond : 0;  // the run's start, whole seconds
    }
    if (const auto k = frame_tick(f, last_tick)) {
      last_tick = std::max(last_tick, *k);
      sim_ns = std::max(sim_ns, static_cast<std::int64_t>(std::llround(static_cast<double>(*k) * period_s * 1e9)));
    }
    f.timestamp_ns = epoch_ns + sim_ns;
    if (!append_line(w, f, iface.c_str()) && w.error() == 0)
      throw std::runtime_error(out.string() + ": frame " + std::to_string(n + 1) + " cannot be formatted");
    ++n;
  }
  if (in.malformed_lines() > 0)
    throw std::runtime_error(wall_log.string() + ": " + std::to_string(in.malformed_lines()) + " malformed line(s)");
  w.commit();  // throws WriteError naming `out`, the bytes and the cause
  return n;
}

CanRecorder::CanRecorder(const std::string& uri, const fs::path& dir)
    : log_(std::make_unique<reports::AtomicFile>(dir / "can.log")) {
  stamps_.reserve(1 << 14);
  hil_io::BusOptions bo;
  bo.rx_queue_capacity = 1 << 12;
  try {
    bus_ = hil_io::make_bus(uri, bo);
  } catch (const std::exception& e) {
    log_.reset();
    throw std::runtime_error(std::string("CAN listener: ") + e.what());
  }
  bus_->set_receive_callback([this](const hil_io::CanFrame& f) {
    FrameStamp st;
    st.t_ns = f.timestamp_ns;
    st.bits = f.error ? 0U : hil_io::frame_bits_exact(f);
    st.sync = !f.error && !f.extended && f.id == hil_io::can_id::kSync;
    std::lock_guard<std::mutex> lk(mu_);
    if (stopped_) return;
    if (!f.extended && !f.error && !f.remote) {
      if (f.id == hil_io::can_id::heartbeat(hil_io::NodeId::kController) && f.dlc == 1) {
        ++presence_.heartbeats;
        presence_.last_state = static_cast<std::uint8_t>(f.data[0] & 0x7FU);
      } else if (f.id == hil_io::can_id::kAmplifierCommand && f.dlc == 6) {
        ++presence_.amp_frames;
        if ((f.data[1] & 0x10U) != 0U) {  // Amp_Enable = bit 12
          ++presence_.amp_enable_frames;
          presence_.last_enable = std::chrono::steady_clock::now();
        }
      }
    }
    (void)append_line(*log_, f, kIface);  // a write error is kept by log_ and reported by finish()
    stamps_.push_back(st);
    count_.fetch_add(1, std::memory_order_relaxed);
  });
  try {
    bus_->open();
  } catch (const std::exception& e) {
    bus_.reset();
    log_.reset();
    throw std::runtime_error(std::string("CAN listener: ") + e.what());
  }
}

CanRecorder::~CanRecorder() { discard(); }

ControllerPresence CanRecorder::controller_presence() {
  std::lock_guard<std::mutex> lk(mu_);
  return presence_;
}

void CanRecorder::stop() noexcept {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stopped_ = true;
  }
  if (bus_) bus_->close();
}

BusStats CanRecorder::finish(const fs::path& dest, bool lockstep, double duration_s, double period_s) {
  stop();
  BusStats s;
  {
    std::lock_guard<std::mutex> lk(mu_);
    s = bus_stats(stamps_, lockstep, duration_s, period_s);
  }
  std::uint64_t errors = 0, dropped = 0;
  if (bus_) {
    const auto c = bus_->counters();
    errors = c.errors;
    dropped = c.dropped;
  }
  s.error_frames = errors;
  s.rx_dropped = dropped;
  try {
    if (lockstep && period_s > 0.0) {
      // Lockstep: can.log on simulated time (start second + tick × period), the wall clock in can.wall.log.
      log_->flush();  // throws the write error
      (void)write_simulated_time_log(log_->temp_path(), dest, period_s);
      log_->commit(dest.parent_path() / "can.wall.log");
    } else {
      log_->commit(dest);
    }
  } catch (const std::exception& e) {
    s.record_error = e.what();
    std::error_code ec;
    fs::remove(dest, ec);  // a can.log whose wall-clock twin was lost is not left either
  }
  log_.reset();
  bus_.reset();
  return s;
}

void CanRecorder::discard() noexcept {
  stop();
  bus_.reset();
  log_.reset();  // removes the temporary
}

}  // namespace finhil::bench
