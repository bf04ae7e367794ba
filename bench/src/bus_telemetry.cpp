// finhil::bench — telemetry of an external controller from the CAN log (see bus_telemetry.hpp).
#include "finhil/bench/bus_telemetry.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include <finhil/controller/reference.hpp>
#include <finhil/hil_io/candump_log.hpp>
#include <finhil/hil_io/codec.hpp>
#include <finhil/plant/plant_card.hpp>

namespace finhil::bench {

std::vector<msg::TelemetrySample> telemetry_from_can_log(const std::filesystem::path& can_log, const RunSpec& run,
                                                         BusTelemetryStats* stats) {
  const Plan& plan = run.plan;
  plant::PlantParams card;
  try {
    card = plant::parse_plant_card(plan.plant_card_yaml, run.plant_card_path.empty() ? plan.run_id : run.plant_card_path);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("bus telemetry: plant card: ") + e.what());
  }
  const double gear = card.gear();
  const controller::ReferenceGenerator ref(plan.reference, gear);
  const auto n = static_cast<std::int64_t>(std::llround(plan.duration_s / plan.control_period_s));

  struct Amp {
    double u_c;
  };
  std::map<std::int64_t, Amp> amp;
  std::map<std::int64_t, double> pot, tach;
  std::int64_t last_tick = -1;
  const auto unwrap = [&](std::uint16_t t16) -> std::int64_t {
    if (last_tick < 0) return t16;
    const auto d = static_cast<std::int16_t>(static_cast<std::uint16_t>(t16 - static_cast<std::uint16_t>(last_tick & 0xFFFF)));
    return last_tick + d;
  };
  BusTelemetryStats st;
  hil_io::CandumpLogReader rd(can_log.string());
  while (auto rec = rd.next()) {
    const hil_io::CanFrame& f = rec->frame;
    if (f.extended || f.error || f.remote) continue;
    switch (f.id) {
      case hil_io::can_id::kSync: {
        hil_io::SyncFrame s;
        if (hil_io::decode(f, s) == hil_io::DecodeStatus::kOk) last_tick = s.tick;
        break;
      }
      case hil_io::can_id::kPotentiometer: {
        hil_io::PotentiometerFrame p;
        if (hil_io::decode(f, p) != hil_io::DecodeStatus::kOk) break;
        const std::int64_t k = unwrap(p.tick);
        if (k > last_tick) last_tick = k;
        pot[k] = p.angle_rad;
        break;
      }
      case hil_io::can_id::kTachometer: {
        hil_io::TachometerFrame t;
        if (hil_io::decode(f, t) == hil_io::DecodeStatus::kOk) tach[unwrap(t.tick)] = t.speed_radps;
        break;
      }
      case hil_io::can_id::kAmplifierCommand: {
        hil_io::AmplifierCommand a;
        if (hil_io::decode(f, a) != hil_io::DecodeStatus::kOk) {
          ++st.bad_amp_frames;
          break;
        }
        const std::int64_t k = unwrap(a.tick);
        if (amp.count(k) == 0U) amp[k] = Amp{a.enable ? a.u_c_V : 0.0};
        break;
      }
      default: break;
    }
  }
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<msg::TelemetrySample> out;
  out.reserve(static_cast<std::size_t>(std::max<std::int64_t>(n, 0)));
  bool have_cmd = false;
  double u_c = 0.0, y = nan;
  for (std::int64_t k = 0; k < n; ++k) {
    std::uint32_t flags = 0;
    if (auto it = amp.find(k); it != amp.end()) {
      u_c = it->second.u_c;
      have_cmd = true;
      ++st.answered_ticks;
    } else if (have_cmd) {
      flags |= 1U;
      ++st.held_ticks;
    }
    if (auto it = pot.find(k); it != pot.end()) y = it->second / gear;
    else flags |= 1U;
    if (!have_cmd) continue;
    const double t = static_cast<double>(k) * plan.control_period_s;
    const controller::RefSample r = ref.motor(t);
    msg::TelemetrySample s;
    s.t_s(t);
    s.u_c(u_c);
    s.y_theta_m(y);
    auto tk = tach.find(k);
    s.y_omega_m(tk != tach.end() ? tk->second : nan);
    s.xd1(r.x1);
    s.xd2(r.x2);
    s.xd2_dot(r.x2_dot);
    s.xhat1(nan);
    s.xhat2(nan);
    s.mu(nan);
    s.p(nan);
    s.rho(nan);
    s.compute_ns(0);
    s.flags(flags);
    out.push_back(s);
  }
  if (stats != nullptr) *stats = st;
  return out;
}

}  // namespace finhil::bench
