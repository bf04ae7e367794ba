#pragma once
// finhil::bench — the bench's passive listener on a run's CAN bus: every frame it sees goes to a candump
// log (`(sec.usec) vcan0 ID#DATA`, replayable with canplayer) in a temporary file, which finish() renames
// into place. It never transmits.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace finhil::hil_io {
class Bus;
}  // namespace finhil::hil_io
namespace finhil::reports {
class AtomicFile;
}  // namespace finhil::reports

namespace finhil::bench {

/// What status.json's "bus" reports. Lockstep: per simulated second (the run's ticks are bus time, counted
/// by SYNC frames); real time: per wall second.
struct BusStats {
  std::uint64_t frames = 0;
  std::uint64_t bits = 0;            ///< exact frame bits (with the stuff bits of each frame)
  std::uint64_t sync_frames = 0;
  std::uint64_t error_frames = 0;
  std::uint64_t rx_dropped = 0;      ///< the listener's own losses (socket overflow)
  double load_percent = 0.0;         ///< mean over the run at bitrate_bps
  double load_percent_max = 0.0;     ///< max over 100 ms windows
  double frames_per_s = 0.0;
  double bitrate_bps = 1e6;
  /// Why can.log could not be written (path, bytes written, cause: a full disk is "No space left on device
  /// (ENOSPC)"); "" when it was. The log is then absent, never cut short under its final name.
  std::string record_error;
};

/// Bus load of a frame list. `lockstep`: windows of `window_ticks` SYNC frames of `period_s` each; else
/// windows of 100 ms of frame timestamps. The mean is normalised by `duration_s`, or in real time by the span of
/// the frames' timestamps when that is longer (the pre-run traffic is recorded too).
struct FrameStamp {
  std::int64_t t_ns = 0;
  std::uint32_t bits = 0;
  bool sync = false;
};
[[nodiscard]] BusStats bus_stats(const std::vector<FrameStamp>& frames, bool lockstep, double duration_s,
                                 double period_s, double bitrate_bps = 1e6);

/// What the listener saw of the Controller node (pre-run checks of an external controller).
struct ControllerPresence {
  std::uint64_t heartbeats = 0;        ///< HB_CONTROLLER 0x702 frames (DLC 1)
  std::uint8_t last_state = 0xFF;      ///< NMT state of the last one (0xFF: none)
  std::uint64_t amp_frames = 0;        ///< AMP_CMD 0x101 frames (any)
  std::uint64_t amp_enable_frames = 0; ///< of which with Amp_Enable = 1
  /// When the listener saw the last AMP_CMD with Amp_Enable = 1 (steady clock; empty: none yet).
  std::chrono::steady_clock::time_point last_enable{};
};

/// Rewrites a candump log on simulated time (lockstep): every frame gets the time E + k × period_s, k the newest
/// tick carried so far (SYNC's 32-bit tick; the 16-bit tick of POT, TACH, ACT_STATUS, FIN_CMD and AMP_CMD,
/// unwrapped), never decreasing; frames without a tick (heartbeats) get the time of the frame before. E, the
/// run's start epoch, is the first frame's wall-clock stamp rounded down to a whole second, so tick k's frames are
/// stamped E + k·T and stamp − E (the fraction, for runs under a second) is the `t_s` of timeseries.csv.
/// (A zero epoch would do for python-can but not for can-utils' log2asc, which takes second 0 as "no start
/// time yet".) `out` is written atomically (temporary + rename). Returns the lines written; throws
/// std::runtime_error naming the file on a malformed line, reports::WriteError on a write error.
std::uint64_t write_simulated_time_log(const std::filesystem::path& wall_log, const std::filesystem::path& out,
                                       double period_s);

class CanRecorder {
 public:
  /// Opens the bus `uri` as a listener (throws std::runtime_error naming the URI) and the log streamed to a
  /// temporary file `<dir>/.can.log.tmp.RANDOM` (dir must exist). A write error while recording is kept (the
  /// first one: path, bytes, cause) and the later frames are not written.
  CanRecorder(const std::string& uri, const std::filesystem::path& dir);
  ~CanRecorder();
  CanRecorder(const CanRecorder&) = delete;
  CanRecorder& operator=(const CanRecorder&) = delete;

  /// Stops listening, flushes and renames the log to `dest` (atomic). Returns the bus statistics. Lockstep
  /// (period_s > 0): `dest` is on simulated time (write_simulated_time_log) and the wall-clock log (the
  /// listener's CLOCK_REALTIME receive stamps, same lines) goes to can.wall.log next to it. A write failure
  /// (a full disk) does not throw: no log is left under `dest` and BusStats::record_error names it
  /// (write_run_records then marks the run's records incomplete).
  BusStats finish(const std::filesystem::path& dest, bool lockstep, double duration_s, double period_s);
  /// Stops listening and removes the temporary log (run abandoned).
  void discard() noexcept;
  [[nodiscard]] std::uint64_t frames() const noexcept { return count_.load(std::memory_order_relaxed); }
  [[nodiscard]] ControllerPresence controller_presence();

 private:
  void stop() noexcept;
  std::unique_ptr<reports::AtomicFile> log_;
  std::unique_ptr<hil_io::Bus> bus_;
  std::mutex mu_;
  std::vector<FrameStamp> stamps_;
  ControllerPresence presence_;
  std::atomic<std::uint64_t> count_{0};
  bool stopped_ = false;
};

}  // namespace finhil::bench
