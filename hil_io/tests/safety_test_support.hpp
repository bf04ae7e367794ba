#pragma once
// The simulated actuator and helpers shared by the safety interlock tests: contract frames through the real
// codec on a virtual 1 ms clock, seen by the supervisor through a ContractReceiver (as in the controller node).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdint>
#include <string>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"
#include "finhil/hil_io/interlocks.hpp"

namespace finhil::hil_io::safety_test {

constexpr std::int64_t kMs = 1'000'000;
constexpr double kDeg = 0.017453292519943295;

/// A simulated actuator: POT + TACH every 1 ms, ACT_STATUS every 10 ms, HB every 100 ms.
struct FakeActuator {
  double angle_rad = 0.0;
  double speed_radps = 0.0;  // motor speed
  ActuatorState state = ActuatorState::kDisabled;
  NmtState nmt = NmtState::kOperational;
  SensorStatus pot_status{}, tach_status{};
  bool send_pot = true, send_tach = true, send_status = true, send_hb = true;
  bool corrupt_crc = false;  // flip a payload bit after the CRC was computed
  ActuatorFaults faults{};
  AliveCounter pot_ctr, tach_ctr, st_ctr;
  std::uint16_t tick = 0;

  template <typename Sink>
  void step(std::int64_t now_ns, Sink&& sink) {
    const auto ms = now_ns / kMs;
    CanFrame f;
    if (send_pot) {
      PotentiometerFrame p;
      p.counter = pot_ctr.next();
      p.status = pot_status;
      p.tick = tick;
      p.counts = 2048;
      p.angle_rad = angle_rad;
      (void)encode(p, f);
      if (corrupt_crc) f.data[7] ^= 0x01U;
      sink(f);
    }
    if (send_tach) {
      TachometerFrame t;
      t.counter = tach_ctr.next();
      t.tick = tick;
      t.status = tach_status;
      t.speed_radps = speed_radps;
      (void)encode(t, f);
      sink(f);
    }
    if (send_status && ms % 10 == 0) {
      ActuatorStatusFrame s;
      s.counter = st_ctr.next();
      s.state = state;
      s.tick = tick;
      s.faults = faults;
      (void)encode(s, f);
      sink(f);
    }
    if (send_hb && ms % 100 == 0) {
      HeartbeatFrame h{NodeId::kActuator, nmt};
      (void)encode(h, f);
      sink(f);
    }
    ++tick;
  }
};

struct Loop {
  SafetyConfig cfg;
  FakeActuator act;
  ContractReceiver rx{0};
  SafetySupervisor sup{cfg, 0};
  std::int64_t now = 0;
  double u_request = 2.0;
  AmpOutput last{};
  std::int64_t first_disabled_after_stop = -1;
  double max_u_after_stop = 0.0;

  explicit Loop(const SafetyConfig& c = {}) : cfg(c), rx(0), sup(c, 0) {}

  void tick_once() {
    act.step(now, [&](const CanFrame& f) {
      const FrameCheck chk = rx.on_frame(f, now);
      sup.on_frame(chk, rx, now);
    });
    (void)sup.poll(now);
    last = sup.command(now, u_request);
    if (last.stopping) {
      if (!last.enable && first_disabled_after_stop < 0) first_disabled_after_stop = now;
      if (last.enable) max_u_after_stop = std::max(max_u_after_stop, std::fabs(last.u_c_V));
    }
    now += kMs;
  }
  void run_ms(int n) {
    for (int i = 0; i < n; ++i) tick_once();
  }
  /// 500 ms healthy pre-run, then arm.
  void start() {
    run_ms(500);
    const PreRunReport pr = sup.pre_run(now);
    ASSERT_TRUE(pr.ok) << format_stop(pr.first_failure);
    sup.arm(now);
    act.state = ActuatorState::kEnabled;
  }
  /// The stated bound: disable ≤ t_detect + ramp_time + one control period.
  [[nodiscard]] std::int64_t bound_ns() const {
    return sup.event().t_ns + static_cast<std::int64_t>(std::llround(cfg.ramp_time_s * 1e9)) + kMs;
  }
};

// -------------------------------------------------------------------------------------- pre-run checks

}  // namespace finhil::hil_io::safety_test
