// finhil_codec_probe — drives the C++ codec from JSON lines on stdin (one request per line, one JSON reply
// per line on stdout). Used by hil_io/tests/dbc_equivalence.py to prove the codec equals the DBC.
//   {"op":"table"}                                            → the constexpr contract tables
//   {"op":"encode","msg":"POT","path":"typed"|"generic","values":{"Pot_Angle":0.1,…}}
//        typed:   fills the typed struct from the DBC-named values and calls encode() (E2E computed)
//        generic: encode_signal() for each given signal on a zeroed frame (no E2E)
//        → {"hex":"…","status":"ok|clamped|…"}
//   {"op":"decode","msg":"POT","hex":"…"}  → {"status":…,"values":{name: physical},"raw":{name: raw}}
//        values come from the typed decode() (only when status is ok), raw from the generic read_raw()
//   {"op":"e2e_crc","data_id":61825,"hex":"…"}               → {"crc": n}
//   {"op":"pack_raw","dlc":8,"signals":[{"start_bit":7,"length":12,"byte_order":"big","signed":true,"raw":-5}]}
//        → {"hex":"…"}  generic write_raw() with ad-hoc specs (Motorola cross-check against canmatrix)
//   {"op":"unpack_raw","hex":"…","signals":[…]}              → {"raw":[…]}
#include <cstdio>
#include <iostream>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"

using nlohmann::json;
using namespace finhil::hil_io;

namespace {

std::string to_hex(const CanFrame& f) {
  std::string s;
  char b[3];
  for (std::size_t i = 0; i < f.dlc; ++i) {
    std::snprintf(b, sizeof b, "%02X", f.data[i]);
    s += b;
  }
  return s;
}

bool from_hex(const std::string& h, CanFrame& f) {
  if (h.size() % 2 != 0 || h.size() / 2 > 64) return false;
  f.dlc = static_cast<std::uint8_t>(h.size() / 2);
  for (std::size_t i = 0; i < f.dlc; ++i) f.data[i] = static_cast<std::uint8_t>(std::stoul(h.substr(2 * i, 2), nullptr, 16));
  return true;
}

double num(const json& v, const char* k) { return v.contains(k) ? v.at(k).get<double>() : 0.0; }
template <class T>
T integer(const json& v, const char* k) {
  return v.contains(k) ? static_cast<T>(v.at(k).get<long long>()) : T{};
}
bool flag(const json& v, const char* k) { return v.contains(k) && v.at(k).get<double>() != 0.0; }

SensorStatus sensor(const json& v, const std::string& p) {
  return {flag(v, (p + "_Fault").c_str()), flag(v, (p + "_ClipLow").c_str()), flag(v, (p + "_ClipHigh").c_str()),
          flag(v, (p + "_Emulated").c_str())};
}
void sensor_out(json& o, const std::string& p, const SensorStatus& s) {
  o[p + "_Fault"] = s.fault ? 1 : 0;
  o[p + "_ClipLow"] = s.clip_low ? 1 : 0;
  o[p + "_ClipHigh"] = s.clip_high ? 1 : 0;
  o[p + "_Emulated"] = s.emulated ? 1 : 0;
}

json table() {
  json msgs = json::array();
  for (const auto& m : kMessages) {
    json sigs = json::array();
    for (const auto& s : m.signals) {
      sigs.push_back({{"name", std::string(s.name)}, {"start_bit", s.start_bit}, {"length", s.length},
                      {"byte_order", s.order == ByteOrder::kLittleEndian ? "little" : "big"},
                      {"signed", s.is_signed}, {"scale", s.scale}, {"offset", s.offset}, {"min", s.minimum},
                      {"max", s.maximum}, {"unit", std::string(s.unit)}, {"raw_min", raw_min(s)},
                      {"raw_max", raw_max(s)}});
    }
    msgs.push_back({{"name", std::string(m.name)}, {"id", m.id}, {"dlc", m.dlc},
                    {"sender", static_cast<int>(m.sender)}, {"e2e", m.e2e}, {"data_id", m.data_id},
                    {"cycle_time_ms", m.cycle_time_ms}, {"timeout_ns", m.default_timeout_ns}, {"signals", sigs}});
  }
  return {{"messages", msgs}};
}

const MessageSpec* by_name(const std::string& n) {
  for (const auto& m : kMessages) {
    if (m.name == n) return &m;
  }
  return nullptr;
}

EncodeStatus encode_typed(const MessageSpec& m, const json& v, CanFrame& f) {
  switch (m.message) {
    case MessageId::kSync:
      return encode(SyncFrame{integer<std::uint8_t>(v, "Sync_Counter"), integer<std::uint32_t>(v, "Sync_Tick"),
                              num(v, "Sync_Period")}, f);
    case MessageId::kAmplifierCommand:
      return encode(AmplifierCommand{integer<std::uint8_t>(v, "Amp_Counter"), flag(v, "Amp_Enable"),
                                     flag(v, "Amp_FaultReset"), integer<std::uint16_t>(v, "Amp_Tick"),
                                     num(v, "Amp_Uc")}, f);
    case MessageId::kPotentiometer:
      return encode(PotentiometerFrame{integer<std::uint8_t>(v, "Pot_Counter"), sensor(v, "Pot"),
                                       integer<std::uint16_t>(v, "Pot_Tick"), integer<std::uint16_t>(v, "Pot_Counts"),
                                       num(v, "Pot_Angle")}, f);
    case MessageId::kTachometer:
      return encode(TachometerFrame{integer<std::uint8_t>(v, "Tach_Counter"), sensor(v, "Tach"),
                                    integer<std::uint16_t>(v, "Tach_Tick"), integer<std::int16_t>(v, "Tach_Counts"),
                                    num(v, "Tach_Speed")}, f);
    case MessageId::kActuatorStatus: {
      ActuatorStatusFrame s;
      s.counter = integer<std::uint8_t>(v, "St_Counter");
      s.state = static_cast<ActuatorState>(integer<std::uint8_t>(v, "St_State"));
      s.tick = integer<std::uint16_t>(v, "St_Tick");
      s.faults = {flag(v, "St_AmpSaturated"), flag(v, "St_OverCurrent"), flag(v, "St_WatchdogTripped"),
                  flag(v, "St_EndStopNeg"),   flag(v, "St_EndStopPos"),  flag(v, "St_SafeState"),
                  flag(v, "St_E2eErrorSeen"), flag(v, "St_SensorFault")};
      s.e2e_error_count = integer<std::uint8_t>(v, "St_E2eErrorCount");
      s.current_A = num(v, "St_Current");
      return encode(s, f);
    }
    case MessageId::kFinCommand:
      return encode(FinCommandFrame{integer<std::uint8_t>(v, "Fc_Counter"), flag(v, "Fc_RateValid"),
                                    integer<std::uint16_t>(v, "Fc_Tick"), num(v, "Fc_Angle"), num(v, "Fc_Rate")},
                    f);
    case MessageId::kAppliedCommand:
      return encode(AppliedCommandFrame{integer<std::uint8_t>(v, "Ap_Counter"), flag(v, "Ap_Valid"),
                                        flag(v, "Ap_Enable"), integer<std::uint16_t>(v, "Ap_Tick"),
                                        integer<std::uint16_t>(v, "Ap_CmdTick"),
                                        integer<std::uint8_t>(v, "Ap_CmdCounter"), num(v, "Ap_Age")},
                    f);
    default: {
      const auto node = static_cast<NodeId>(m.id - can_id::kHeartbeatBase);
      return encode(HeartbeatFrame{node, static_cast<NmtState>(integer<std::uint8_t>(v, m.signals[0].name.data()))},
                    f);
    }
  }
}

DecodeStatus decode_typed(const MessageSpec& m, const CanFrame& f, json& o) {
  DecodeStatus st;
  switch (m.message) {
    case MessageId::kSync: {
      SyncFrame s;
      st = decode(f, s);
      if (st == DecodeStatus::kOk) o = {{"Sync_Counter", s.counter}, {"Sync_Tick", s.tick}, {"Sync_Period", s.period_s}};
      return st;
    }
    case MessageId::kAmplifierCommand: {
      AmplifierCommand s;
      st = decode(f, s);
      if (st == DecodeStatus::kOk)
        o = {{"Amp_Counter", s.counter}, {"Amp_Enable", s.enable ? 1 : 0}, {"Amp_FaultReset", s.fault_reset ? 1 : 0},
             {"Amp_Tick", s.tick}, {"Amp_Uc", s.u_c_V}};
      return st;
    }
    case MessageId::kPotentiometer: {
      PotentiometerFrame s;
      st = decode(f, s);
      if (st == DecodeStatus::kOk) {
        o = {{"Pot_Counter", s.counter}, {"Pot_Tick", s.tick}, {"Pot_Counts", s.counts}, {"Pot_Angle", s.angle_rad}};
        sensor_out(o, "Pot", s.status);
      }
      return st;
    }
    case MessageId::kTachometer: {
      TachometerFrame s;
      st = decode(f, s);
      if (st == DecodeStatus::kOk) {
        o = {{"Tach_Counter", s.counter}, {"Tach_Tick", s.tick}, {"Tach_Counts", s.counts},
             {"Tach_Speed", s.speed_radps}};
        sensor_out(o, "Tach", s.status);
      }
      return st;
    }
    case MessageId::kActuatorStatus: {
      ActuatorStatusFrame s;
      st = decode(f, s);
      if (st == DecodeStatus::kOk) {
        const ActuatorFaults& fl = s.faults;
        o = {{"St_Counter", s.counter}, {"St_State", static_cast<int>(s.state)}, {"St_Tick", s.tick},
             {"St_AmpSaturated", fl.amp_saturated ? 1 : 0}, {"St_OverCurrent", fl.over_current ? 1 : 0},
             {"St_WatchdogTripped", fl.watchdog_tripped ? 1 : 0}, {"St_EndStopNeg", fl.end_stop_neg ? 1 : 0},
             {"St_EndStopPos", fl.end_stop_pos ? 1 : 0}, {"St_SafeState", fl.safe_state ? 1 : 0},
             {"St_E2eErrorSeen", fl.e2e_error_seen ? 1 : 0}, {"St_SensorFault", fl.sensor_fault ? 1 : 0},
             {"St_E2eErrorCount", s.e2e_error_count}, {"St_Current", s.current_A}};
      }
      return st;
    }
    case MessageId::kFinCommand: {
      FinCommandFrame s;
      st = decode(f, s);
      if (st == DecodeStatus::kOk)
        o = {{"Fc_Counter", s.counter}, {"Fc_RateValid", s.rate_valid ? 1 : 0}, {"Fc_Tick", s.tick},
             {"Fc_Angle", s.angle_rad}, {"Fc_Rate", s.rate_radps}};
      return st;
    }
    case MessageId::kAppliedCommand: {
      AppliedCommandFrame s;
      st = decode(f, s);
      if (st == DecodeStatus::kOk)
        o = {{"Ap_Counter", s.counter}, {"Ap_Valid", s.valid ? 1 : 0}, {"Ap_Enable", s.enable ? 1 : 0},
             {"Ap_Tick", s.tick}, {"Ap_CmdTick", s.cmd_tick}, {"Ap_CmdCounter", s.cmd_counter}, {"Ap_Age", s.age_s}};
      return st;
    }
    default: {
      HeartbeatFrame s;
      st = decode(f, s);
      if (st == DecodeStatus::kOk) {
        if (s.node != static_cast<NodeId>(m.id - can_id::kHeartbeatBase)) return DecodeStatus::kWrongId;
        o = {{std::string(m.signals[0].name), static_cast<int>(s.state)}};
      }
      return st;
    }
  }
}

json handle(const json& req) {
  const std::string op = req.at("op").get<std::string>();
  if (op == "table") return table();
  if (op == "e2e_crc") {
    CanFrame f;
    if (!from_hex(req.at("hex").get<std::string>(), f)) return {{"error", "bad hex"}};
    return {{"crc", e2e_p01_crc(req.at("data_id").get<std::uint16_t>(), {f.data.data(), f.dlc})}};
  }
  if (op == "pack_raw" || op == "unpack_raw") {
    CanFrame f;
    if (op == "pack_raw") {
      f.dlc = req.at("dlc").get<std::uint8_t>();
    } else if (!from_hex(req.at("hex").get<std::string>(), f)) {
      return {{"error", "bad hex"}};
    }
    json raws = json::array();
    for (const auto& js : req.at("signals")) {
      const SignalSpec s{"adhoc", js.at("start_bit").get<std::uint16_t>(), js.at("length").get<std::uint8_t>(),
                         js.at("byte_order").get<std::string>() == "big" ? ByteOrder::kBigEndian
                                                                         : ByteOrder::kLittleEndian,
                         js.at("signed").get<bool>(), 1.0, 0.0, 0.0, 0.0, ""};
      const std::span<std::uint8_t> pl(f.data.data(), f.dlc);
      if (op == "pack_raw") {
        if (write_raw(pl, s, js.at("raw").get<std::int64_t>()) != DecodeStatus::kOk) return {{"error", "out of frame"}};
      } else {
        std::int64_t r = 0;
        if (read_raw(pl, s, r) != DecodeStatus::kOk) return {{"error", "out of frame"}};
        raws.push_back(r);
      }
    }
    if (op == "pack_raw") return {{"hex", to_hex(f)}};
    return {{"raw", raws}};
  }
  const MessageSpec* m = by_name(req.at("msg").get<std::string>());
  if (m == nullptr) return {{"error", "unknown message"}};
  if (op == "encode") {
    CanFrame f;
    const json& v = req.at("values");
    EncodeStatus st = EncodeStatus::kOk;
    if (req.value("path", "typed") == "typed") {
      st = encode_typed(*m, v, f);
    } else {
      init_frame(f, *m);
      for (const auto& [k, val] : v.items()) {
        const SignalSpec* s = find_signal(*m, k);
        if (s == nullptr) return {{"error", "unknown signal " + k}};
        st = worst(st, encode_signal(f, *s, val.get<double>()));
      }
    }
    if (f.id != m->id || f.dlc != m->dlc) return {{"error", "typed encoder wrote the wrong id/dlc"}};
    return {{"hex", to_hex(f)}, {"status", to_string(st)}};
  }
  if (op == "decode") {
    CanFrame f;
    if (!from_hex(req.at("hex").get<std::string>(), f)) return {{"error", "bad hex"}};
    f.id = m->id;
    json values = json::object();
    const DecodeStatus st = decode_typed(*m, f, values);
    json raw = json::object();
    for (const auto& s : m->signals) {
      std::int64_t r = 0;
      if (read_raw({f.data.data(), f.dlc}, s, r) == DecodeStatus::kOk) raw[std::string(s.name)] = r;
    }
    return {{"status", to_string(st)}, {"values", values}, {"raw", raw}};
  }
  return {{"error", "unknown op " + op}};
}

}  // namespace

int main() {
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line.empty()) continue;
    json reply;
    try {
      reply = handle(json::parse(line));
    } catch (const std::exception& e) {
      reply = {{"error", e.what()}};
    }
    std::cout << reply.dump() << '\n' << std::flush;
  }
  return 0;
}
