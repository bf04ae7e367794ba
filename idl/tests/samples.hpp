#pragma once
// Deterministic test samples (the Cyclone C subscriber, cyclone_sub.c, checks the very same values).
#include <cstdint>
#include <string>

#include <finhil/dds/topics.hpp>

namespace finhil::dds::test {

// A plant card longer than fastddsgen's 255-character string bound estimate.
inline std::string long_text(std::size_t n) {
  std::string s;
  s.reserve(n);
  for (std::size_t i = 0; i < n; ++i) s.push_back(static_cast<char>('a' + static_cast<int>(i % 26)));
  return s;
}

inline msg::Plan make_plan(const std::string& run_id) {
  msg::Plan p;
  p.run_id(run_id);
  p.suite("dds-test");
  p.scenario("paper_sine");
  p.seed(0x0123456789ABCDEFULL);
  p.time_mode(msg::TIME_LOCKSTEP);
  p.duration_s(2.5);
  p.settle_time_s(0.5);
  p.control_period_s(1e-3);
  p.start_delay_s(0.25);
  p.plant_card_yaml(long_text(3000));
  p.plant_overrides().push_back([] { msg::KeyValue kv; kv.key("J_m"); kv.value("1.5e-5"); return kv; }());
  p.controller().name("robust_observer");
  for (int i = 0; i < 3; ++i) {
    msg::KeyValue kv;
    kv.key("k" + std::to_string(i));
    kv.value(std::to_string(i * 10));
    p.controller().params().push_back(kv);
  }
  auto& r = p.reference();
  r.kind(msg::REF_TABLE);
  r.axis(msg::AXIS_MOTOR);
  r.amplitude_rad(0.125);
  r.offset_rad(-0.0625);
  r.frequency_hz(0.5);
  r.frequency_end_hz(4.0);
  r.phase_rad(0.75);
  r.t_start_s(0.1);
  r.ramp_s(0.2);
  r.hold_s(0.3);
  r.sweep_s(1.5);
  for (int i = 0; i < 50; ++i) {
    r.table_t_s().push_back(0.01 * i);
    r.table_value_rad().push_back(0.001 * i * i);
  }
  for (int s = 0; s < 2; ++s) {
    msg::LoadSegment seg;
    seg.t_start_s(1.0 * s);
    seg.model(s == 0 ? msg::LOAD_EQ14 : msg::LOAD_EQ15);
    for (std::size_t k = 0; k < 5; ++k) seg.d()[k] = 0.1 * static_cast<double>(k + 1) + static_cast<double>(s);
    seg.extra_torque_nm(0.05 * s);
    p.load().push_back(seg);
  }
  msg::FlowSegment f;
  f.t_start_s(0.0);
  f.u_mps(1.5);
  f.ramp_s(0.5);
  p.flow().push_back(f);
  msg::SensorFault sf;
  sf.kind(msg::SF_TACH_STUCK);
  sf.t_start_s(1.0);
  sf.t_end_s(-1.0);
  sf.value(3.25);
  p.sensor_faults().push_back(sf);
  msg::CanFault cf;
  cf.kind(msg::CF_DELAY);
  cf.can_id(0xFFFFFFFFu);
  cf.node_id(7);
  cf.probability(0.125);
  cf.delay_s(2e-3);
  cf.jitter_s(5e-4);
  cf.t_start_s(0.5);
  cf.t_end_s(1.5);
  p.can_faults().push_back(cf);
  p.can_uri("udp://239.255.70.1:47001");
  p.watchdog_s(0.02);
  return p;
}

inline constexpr std::uint32_t kTelemetrySamples = 200;

inline msg::TelemetryBatch make_telemetry(const std::string& run_id, std::uint32_t batch_index) {
  msg::TelemetryBatch b;
  b.run_id(run_id);
  b.batch_index(batch_index);
  for (std::uint32_t j = 0; j < kTelemetrySamples; ++j) {
    const double x = static_cast<double>(batch_index * kTelemetrySamples + j);
    msg::TelemetrySample s;
    s.t_s(x * 1e-3);
    s.u_c(0.25 * x - 1.0);
    s.y_theta_m(x / 3.0);
    s.y_omega_m(-x / 7.0);
    s.xd1(x * 0.5);
    s.xd2(x * 0.25);
    s.xd2_dot(x * 0.125);
    s.xhat1(x + 0.5);
    s.xhat2(x - 0.5);
    s.mu(1.0 / (x + 1.0));
    s.p(2.0 * x);
    s.rho(3.0 * x);
    s.compute_ns(1000 + j);
    s.flags(j % 8);
    b.samples().push_back(s);
  }
  return b;
}

}  // namespace finhil::dds::test
