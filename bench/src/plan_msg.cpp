// bench::Plan ⇄ msg::Plan, field by field (enum orders are the same in scenario.hpp and finhil.idl).
#include "finhil/bench/plan_msg.hpp"

#include "finhil/dds/reference_def.hpp"

#include <vector>

namespace finhil::bench {
namespace {

std::vector<msg::KeyValue> kv_to_msg(const std::vector<KeyValue>& in) {
  std::vector<msg::KeyValue> out;
  out.reserve(in.size());
  for (const auto& p : in) {
    msg::KeyValue k;
    k.key(p.key);
    k.value(p.value);
    out.push_back(std::move(k));
  }
  return out;
}

std::vector<KeyValue> kv_from_msg(const std::vector<msg::KeyValue>& in) {
  std::vector<KeyValue> out;
  out.reserve(in.size());
  for (const auto& p : in) out.push_back({p.key(), p.value()});
  return out;
}

// The enums are declared in the same order on both sides; these static_asserts keep it so.
static_assert(static_cast<int>(TimeMode::kRealtime) == static_cast<int>(msg::TIME_REALTIME));
static_assert(static_cast<int>(RefKind::kTable) == static_cast<int>(msg::REF_TABLE));
static_assert(static_cast<int>(RefKind::kTrapezoid) == static_cast<int>(msg::REF_TRAPEZOID));
static_assert(static_cast<int>(RefAxis::kMotor) == static_cast<int>(msg::AXIS_MOTOR));
static_assert(static_cast<int>(LoadModelKind::kEq15) == static_cast<int>(msg::LOAD_EQ15));
static_assert(static_cast<int>(SensorFaultKind::kPotNoiseBurst) == static_cast<int>(msg::SF_POT_NOISE_BURST));
static_assert(static_cast<int>(SensorFaultKind::kTachStuck) == static_cast<int>(msg::SF_TACH_STUCK));
static_assert(static_cast<int>(CanFaultKind::kBusOff) == static_cast<int>(msg::CF_BUS_OFF));
static_assert(static_cast<int>(CanFaultKind::kCorrupt) == static_cast<int>(msg::CF_CORRUPT));

template <class To, class From>
To cast_enum(From v) {
  return static_cast<To>(static_cast<std::uint32_t>(v));
}

}  // namespace

msg::Plan to_msg(const Plan& p) {
  msg::Plan m;
  m.run_id(p.run_id);
  m.suite(p.suite);
  m.scenario(p.scenario);
  m.seed(p.seed);
  m.time_mode(cast_enum<msg::TimeMode>(p.time_mode));
  m.duration_s(p.duration_s);
  m.settle_time_s(p.settle_time_s);
  m.control_period_s(p.control_period_s);
  m.start_delay_s(p.start_delay_s);
  m.plant_card_yaml(p.plant_card_yaml);
  m.plant_overrides(kv_to_msg(p.plant_overrides));
  msg::ControllerSpec c;
  c.name(p.controller.name);
  c.params(kv_to_msg(p.controller.params));
  m.controller(std::move(c));

  m.reference(dds::reference_to_def(p.reference));

  std::vector<msg::LoadSegment> load;
  for (const auto& s : p.load) {
    msg::LoadSegment ms;
    ms.t_start_s(s.t_start_s);
    ms.model(cast_enum<msg::LoadModelKind>(s.model));
    ms.d(s.d);
    ms.extra_torque_nm(s.extra_torque_nm);
    load.push_back(ms);
  }
  m.load(std::move(load));
  std::vector<msg::FlowSegment> flow;
  for (const auto& s : p.flow) {
    msg::FlowSegment ms;
    ms.t_start_s(s.t_start_s);
    ms.u_mps(s.u_mps);
    ms.ramp_s(s.ramp_s);
    flow.push_back(ms);
  }
  m.flow(std::move(flow));
  std::vector<msg::SensorFault> sf;
  for (const auto& s : p.sensor_faults) {
    msg::SensorFault ms;
    ms.kind(cast_enum<msg::SensorFaultKind>(s.kind));
    ms.t_start_s(s.t_start_s);
    ms.t_end_s(s.t_end_s);
    ms.value(s.value);
    sf.push_back(ms);
  }
  m.sensor_faults(std::move(sf));
  std::vector<msg::CanFault> cf;
  for (const auto& s : p.can_faults) {
    msg::CanFault ms;
    ms.kind(cast_enum<msg::CanFaultKind>(s.kind));
    ms.can_id(s.can_id);
    ms.node_id(s.node_id);
    ms.probability(s.probability);
    ms.delay_s(s.delay_s);
    ms.jitter_s(s.jitter_s);
    ms.t_start_s(s.t_start_s);
    ms.t_end_s(s.t_end_s);
    cf.push_back(ms);
  }
  m.can_faults(std::move(cf));
  m.can_uri(p.can_uri);
  m.watchdog_s(p.watchdog_s);
  return m;
}

Plan from_msg(const msg::Plan& m) {
  Plan p;
  p.run_id = m.run_id();
  p.suite = m.suite();
  p.scenario = m.scenario();
  p.seed = m.seed();
  p.time_mode = cast_enum<TimeMode>(m.time_mode());
  p.duration_s = m.duration_s();
  p.settle_time_s = m.settle_time_s();
  p.control_period_s = m.control_period_s();
  p.start_delay_s = m.start_delay_s();
  p.plant_card_yaml = m.plant_card_yaml();
  p.plant_overrides = kv_from_msg(m.plant_overrides());
  p.controller.name = m.controller().name();
  p.controller.params = kv_from_msg(m.controller().params());
  p.reference = dds::reference_from_plan(m.reference());
  for (const auto& s : m.load())
    p.load.push_back({s.t_start_s(), cast_enum<LoadModelKind>(s.model()), s.d(), s.extra_torque_nm()});
  for (const auto& s : m.flow()) p.flow.push_back({s.t_start_s(), s.u_mps(), s.ramp_s()});
  for (const auto& s : m.sensor_faults())
    p.sensor_faults.push_back({cast_enum<SensorFaultKind>(s.kind()), s.t_start_s(), s.t_end_s(), s.value()});
  for (const auto& s : m.can_faults())
    p.can_faults.push_back({cast_enum<CanFaultKind>(s.kind()), s.can_id(), s.node_id(), s.probability(),
                            s.delay_s(), s.jitter_s(), s.t_start_s(), s.t_end_s()});
  p.can_uri = m.can_uri();
  p.watchdog_s = m.watchdog_s();
  return p;
}

}  // namespace finhil::bench
