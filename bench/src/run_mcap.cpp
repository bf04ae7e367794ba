// run.mcap (finhil/bench/run_mcap.hpp, docs/records.md §run.mcap).
#include "finhil/bench/run_mcap.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <vector>

#include <finhil/msg/finhilPubSubTypes.h>
#include <nlohmann/json.hpp>

#include "finhil/bench/plan_msg.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"
#include "finhil/hil_io/frames.hpp"
#include "finhil/mcap/writer.hpp"
#include "finhil/reports/atomic_file.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace finhil::bench {
namespace {

std::uint64_t ns_of(double t_s) { return t_s > 0.0 && std::isfinite(t_s) ? static_cast<std::uint64_t>(std::llround(t_s * 1e9)) : 0U; }

// Fast DDS's serialisation of a generated type, as on the wire: encapsulation header (CDR_LE) + XCDR1 body.
template <class PubSub, class T>
class Cdr {
 public:
  const std::vector<std::uint8_t>& operator()(const T& v) {
    auto* p = const_cast<T*>(&v);  // the Fast DDS 2.x TopicDataType API takes void*; serialize() does not modify
    const std::uint32_t size = type_.getSerializedSizeProvider(p)();
    if (payload_.max_size < size) payload_.reserve(size);
    if (!type_.serialize(p, &payload_))
      throw std::runtime_error("run.mcap: CDR serialisation of " + std::string(type_.getName()) + " failed");
    out_.assign(payload_.data, payload_.data + payload_.length);
    return out_;
  }

 private:
  PubSub type_;
  eprosima::fastrtps::rtps::SerializedPayload_t payload_;
  std::vector<std::uint8_t> out_;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error(p.string() + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A CSV cell as a JSON number (the writer prints %.17g); a non-finite or non-numeric cell is null.
void append_number(std::string& out, std::string_view cell) {
  const std::string c(cell);
  char* end = nullptr;
  const double v = std::strtod(c.c_str(), &end);
  if (end == c.c_str() || *end != '\0' || !std::isfinite(v)) {
    out += "null";
  } else {
    out += c;
  }
}

struct CanEntry {
  hil_io::CanFrame frame;
  std::uint64_t log_ns, wall_ns;
};

// can.log's frames with their log time: lockstep = the simulated time of the last SYNC before the frame
// (Sync_Tick × control period); real time = wall time − the wall time of tick 0 (from the first SYNC).
std::vector<CanEntry> can_entries(const fs::path& path, bool lockstep, double period_s) {
  std::vector<CanEntry> out;
  hil_io::CandumpLogReader r(path.string());
  const hil_io::MessageSpec& sync = hil_io::message_spec(hil_io::MessageId::kSync);
  const hil_io::SignalSpec* tick_sig = hil_io::find_signal(sync, "Sync_Tick");
  std::uint64_t sim_ns = 0;
  std::optional<std::int64_t> t0_wall;
  while (auto rec = r.next()) {
    const hil_io::CanFrame& f = rec->frame;
    double tick = 0.0;
    if (!f.extended && f.id == sync.id && tick_sig &&
        hil_io::check_structure(f, sync) == hil_io::DecodeStatus::kOk &&
        hil_io::decode_signal(f, *tick_sig, tick) == hil_io::DecodeStatus::kOk) {
      sim_ns = ns_of(tick * period_s);
      if (!t0_wall) t0_wall = f.timestamp_ns - static_cast<std::int64_t>(sim_ns);
    }
    const std::uint64_t wall = f.timestamp_ns > 0 ? static_cast<std::uint64_t>(f.timestamp_ns) : 0U;
    std::uint64_t log = sim_ns;
    if (!lockstep) log = t0_wall && f.timestamp_ns > *t0_wall ? static_cast<std::uint64_t>(f.timestamp_ns - *t0_wall) : 0U;
    out.push_back(CanEntry{f, log, wall});
  }
  if (r.malformed_lines() > 0)
    throw std::runtime_error(path.string() + ": " + std::to_string(r.malformed_lines()) + " malformed line(s)");
  return out;
}

// The per-frame JSON is built by hand (tens of thousands of frames a run): shortest round-trip numbers.
template <class T>
void put_num(std::string& out, T v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
void put_bool(std::string& out, const char* key, bool v) {
  out += key;
  out += v ? "true" : "false";
}

void can_frame_json(std::string& out, const CanEntry& e) {
  const hil_io::CanFrame& f = e.frame;
  out.assign("{\"id\":");
  put_num(out, f.id);
  put_bool(out, ",\"extended\":", f.extended);
  put_bool(out, ",\"remote\":", f.remote);
  put_bool(out, ",\"error\":", f.error);
  put_bool(out, ",\"fd\":", f.fd);
  out += ",\"dlc\":";
  put_num(out, f.dlc);
  out += ",\"bus_time_ns\":";
  put_num(out, e.wall_ns);
  out += ",\"data\":[";
  for (std::size_t i = 0; i < f.dlc && i < f.data.size(); ++i) {
    if (i) out += ',';
    put_num(out, f.data[i]);
  }
  out += "]}";
}

const char* kCanFrameSchema = R"js({"title":"finhil.CanFrame","description":"one frame of can.log","type":"object",
"properties":{"id":{"type":"integer","description":"11- or 29-bit identifier, no flags"},
"extended":{"type":"boolean"},"remote":{"type":"boolean"},"error":{"type":"boolean"},"fd":{"type":"boolean"},
"dlc":{"type":"integer","description":"payload bytes"},
"data":{"type":"array","items":{"type":"integer","minimum":0,"maximum":255}},
"bus_time_ns":{"type":"integer","description":"CLOCK_REALTIME ns of the bench's listener (can.log timestamp)"}},
"required":["id","dlc","data","bus_time_ns"]})js";

std::string signals_schema(const hil_io::MessageSpec& m) {
  json props{{"valid", {{"type", "boolean"}, {"description", "structure (id, format, DLC) and, for E2E messages, CRC ok"}}},
             {"status", {{"type", "string"}}}};
  for (const auto& s : m.signals) {
    json p{{"type", "number"}};
    if (!s.unit.empty()) p["description"] = std::string(s.unit);
    props[std::string(s.name)] = p;
  }
  return json{{"title", "finhil.dbc." + std::string(m.name)},
              {"description", "DBC-decoded signals of " + std::string(m.name) + " (hil_io/fin_actuator.dbc), physical units"},
              {"type", "object"},
              {"properties", props}}
      .dump();
}

// {"valid": structure and E2E CRC ok, "status": the decode status, SIGNAL: physical value, …} (DBC names are
// identifiers: no JSON escaping needed).
void signals_json(std::string& out, const hil_io::CanFrame& f, const hil_io::MessageSpec& m) {
  const hil_io::DecodeStatus structure = hil_io::check_structure(f, m);
  hil_io::DecodeStatus st = structure;
  if (st == hil_io::DecodeStatus::kOk && m.e2e &&
      f.data[0] != hil_io::e2e_p01_crc(m.data_id, std::span<const std::uint8_t>(f.data.data(), f.dlc)))
    st = hil_io::DecodeStatus::kWrongCrc;
  out.assign("{");
  put_bool(out, "\"valid\":", st == hil_io::DecodeStatus::kOk);
  out += ",\"status\":\"";
  out += hil_io::to_string(st);
  out += '"';
  if (structure == hil_io::DecodeStatus::kOk) {
    for (const auto& s : m.signals) {
      double v = 0.0;
      if (hil_io::decode_signal(f, s, v) != hil_io::DecodeStatus::kOk || !std::isfinite(v)) continue;
      out += ",\"";
      out += s.name;
      out += "\":";
      put_num(out, v);
    }
  }
  out += '}';
}

// One MCAP message to produce, sorted by log time (stable: sources keep their order at equal times).
enum class Src : std::uint8_t { kPlan, kDesign, kTruth, kTelemetry, kCan, kRow, kStatus, kResult };
struct Item {
  std::uint64_t t;
  Src src;
  std::size_t i;
};

}  // namespace

McapSummary write_run_mcap(const fs::path& dir, const RunSpec& spec, const RunData& d) {
  const Plan& plan = spec.plan;
  const bool lockstep = plan.time_mode == TimeMode::kLockstep;
  const std::string time_base = lockstep ? "simulated" : "run";
  std::vector<CanEntry> can;
  std::error_code ec;
  if (fs::exists(dir / "can.log", ec)) can = can_entries(dir / "can.log", lockstep, plan.control_period_s);
  // timeseries.csv rows (comment lines skipped): the header names the JSON keys.
  std::string csv;
  std::vector<std::string> cols;
  std::vector<std::string_view> rows;
  std::vector<double> row_t;
  if (fs::exists(dir / "timeseries.csv", ec)) {
    csv = read_text(dir / "timeseries.csv");
    std::string_view rest(csv);
    bool header = false;
    while (!rest.empty()) {
      const std::size_t nl = rest.find('\n');
      std::string_view line = rest.substr(0, nl);
      rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
      if (line.empty() || line.front() == '#') continue;
      if (!header) {
        header = true;
        for (std::size_t p = 0;;) {
          const std::size_t c = line.find(',', p);
          cols.emplace_back(line.substr(p, c == std::string_view::npos ? std::string_view::npos : c - p));
          if (c == std::string_view::npos) break;
          p = c + 1;
        }
        continue;
      }
      rows.push_back(line);
      row_t.push_back(std::strtod(std::string(line.substr(0, line.find(','))).c_str(), nullptr));
    }
  }
  const msg::Plan plan_msg = to_msg(plan);
  std::vector<const msg::NodeStatus*> statuses;
  for (const auto& [name, s] : d.status) statuses.push_back(&s);

  std::vector<Item> items;
  items.reserve(2 + d.truth.size() + d.telemetry.size() + can.size() + rows.size() + statuses.size() + d.results.size());
  items.push_back({0, Src::kPlan, 0});
  if (d.design) items.push_back({0, Src::kDesign, 0});
  for (std::size_t i = 0; i < d.truth.size(); ++i) items.push_back({ns_of(d.truth[i].t_s()), Src::kTruth, i});
  for (std::size_t i = 0; i < d.telemetry.size(); ++i) items.push_back({ns_of(d.telemetry[i].t_s()), Src::kTelemetry, i});
  for (std::size_t i = 0; i < can.size(); ++i) items.push_back({can[i].log_ns, Src::kCan, i});
  for (std::size_t i = 0; i < rows.size(); ++i) items.push_back({ns_of(row_t[i]), Src::kRow, i});
  const std::uint64_t t_end = ns_of(plan.duration_s);
  for (std::size_t i = 0; i < statuses.size(); ++i) items.push_back({t_end, Src::kStatus, i});
  for (std::size_t i = 0; i < d.results.size(); ++i)
    items.push_back({std::isfinite(d.results[i].t_end_s()) ? ns_of(d.results[i].t_end_s()) : t_end, Src::kResult, i});
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.t < b.t; });

  McapSummary sum;
  reports::write_file_atomic(dir / "run.mcap", [&](std::ostream& os) {
    mcap::WriterOptions wo;
    wo.library = "finhil-mcap (finhil bench)";
    if (mcap::zstd_available()) wo.compression = mcap::Compression::kZstd;  // JSON rows shrink ~10x
    mcap::Writer w(os, wo);
    const std::map<std::string, std::string> meta{{"time_base", time_base}, {"run_id", plan.run_id}};
    const std::string idl = finhil_idl_text();
    auto dds_channel = [&](const char* type, const char* topic) {
      return w.add_channel(w.add_schema(type, "omgidl", idl), topic, "cdr", meta);
    };
    const auto ch_plan = dds_channel("finhil::msg::Plan", "/finhil/plan");
    const auto ch_design = dds_channel("finhil::msg::Design", "/finhil/design");
    const auto ch_truth = dds_channel("finhil::msg::TruthSample", "/finhil/truth");
    const auto ch_tel = dds_channel("finhil::msg::TelemetrySample", "/finhil/telemetry");
    const auto ch_status = dds_channel("finhil::msg::NodeStatus", "/finhil/status");
    const auto ch_result = dds_channel("finhil::msg::RunResult", "/finhil/result");
    const auto ch_can = w.add_channel(w.add_schema("finhil.CanFrame", "jsonschema", kCanFrameSchema), "/can/frames",
                                      "json", meta);
    std::map<std::uint32_t, std::uint16_t> ch_sig;  // CAN id → decoded-signals channel
    for (const auto& m : hil_io::kMessages)
      ch_sig[m.id] = w.add_channel(w.add_schema("finhil.dbc." + std::string(m.name), "jsonschema", signals_schema(m)),
                                   "/can/signals/" + std::string(m.name), "json", meta);
    json ts_props = json::object();
    for (const auto& c : cols) ts_props[c] = json{{"type", "number"}};
    const auto ch_row = w.add_channel(
        w.add_schema("finhil.TimeseriesRow", "jsonschema",
                     json{{"title", "finhil.TimeseriesRow"},
                          {"description", "one row of timeseries.csv (docs/records.md); units in the key names; "
                                          "an absent key = empty cell"},
                          {"type", "object"},
                          {"properties", ts_props}}
                         .dump()),
        "/timeseries", "json", meta);

    Cdr<msg::PlanPubSubType, msg::Plan> plan_cdr;
    Cdr<msg::DesignPubSubType, msg::Design> design_cdr;
    Cdr<msg::TruthSamplePubSubType, msg::TruthSample> truth_cdr;
    Cdr<msg::TelemetrySamplePubSubType, msg::TelemetrySample> tel_cdr;
    Cdr<msg::NodeStatusPubSubType, msg::NodeStatus> status_cdr;
    Cdr<msg::RunResultPubSubType, msg::RunResult> result_cdr;
    std::string row_json, text;
    std::vector<std::string> keys;  // "column": (JSON-quoted once)
    for (const auto& c : cols) keys.push_back(json(c).dump() + ":");
    for (const Item& it : items) {
      switch (it.src) {
        case Src::kPlan: w.write(ch_plan, it.t, it.t, plan_cdr(plan_msg)); break;
        case Src::kDesign: w.write(ch_design, it.t, it.t, design_cdr(*d.design)); break;
        case Src::kTruth: w.write(ch_truth, it.t, it.t, truth_cdr(d.truth[it.i])); break;
        case Src::kTelemetry: w.write(ch_tel, it.t, it.t, tel_cdr(d.telemetry[it.i])); break;
        case Src::kStatus: w.write(ch_status, it.t, it.t, status_cdr(*statuses[it.i])); break;
        case Src::kResult: w.write(ch_result, it.t, it.t, result_cdr(d.results[it.i])); break;
        case Src::kCan: {
          const CanEntry& e = can[it.i];
          can_frame_json(text, e);
          w.write(ch_can, e.log_ns, e.wall_ns, text);
          if (const hil_io::MessageSpec* m = hil_io::find_message(e.frame.id, e.frame.extended)) {
            signals_json(text, e.frame, *m);
            w.write(ch_sig.at(m->id), e.log_ns, e.wall_ns, text);
          }
          break;
        }
        case Src::kRow: {
          row_json.assign("{");
          std::string_view line = rows[it.i];
          bool first = true;
          for (std::size_t k = 0, p = 0; k < cols.size() && p <= line.size(); ++k) {
            const std::size_t c = line.find(',', p);
            const std::string_view cell = line.substr(p, c == std::string_view::npos ? std::string_view::npos : c - p);
            p = c == std::string_view::npos ? line.size() + 1 : c + 1;
            if (cell.empty()) continue;  // not available
            if (!first) row_json += ',';
            first = false;
            row_json += keys[k];
            append_number(row_json, cell);
          }
          row_json += '}';
          w.write(ch_row, it.t, it.t, row_json);
          break;
        }
      }
    }
    w.close();
    sum.bytes = w.bytes_written();
    sum.messages = w.statistics().message_count;
    const std::map<std::uint16_t, std::string> topics = [&] {
      std::map<std::uint16_t, std::string> t{{ch_plan, "/finhil/plan"},   {ch_design, "/finhil/design"},
                                             {ch_truth, "/finhil/truth"}, {ch_tel, "/finhil/telemetry"},
                                             {ch_status, "/finhil/status"}, {ch_result, "/finhil/result"},
                                             {ch_can, "/can/frames"},     {ch_row, "/timeseries"}};
      for (const auto& m : hil_io::kMessages) t[ch_sig.at(m.id)] = "/can/signals/" + std::string(m.name);
      return t;
    }();
    for (const auto& [ch, n] : w.statistics().channel_message_counts) sum.per_topic[topics.at(ch)] = n;
  });
  return sum;
}

}  // namespace finhil::bench
