// `finhil replay RUN_DIR --full`: the run's plan again in lockstep through a RunSlot (real nodes, DDS, udp CAN),
// then the two records compared: timeseries.csv cell by cell, can.log payloads per CAN id, verdict and metrics.
#include "finhil/bench/replay.hpp"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <finhil/reports/score.hpp>

#include "finhil/bench/orchestrator.hpp"
#include "finhil/bench/run_slot.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "replay_records.hpp"

namespace fs = std::filesystem;

namespace finhil::bench {

namespace {

/// The time series columns that are wall-clock measurements, not results: never compared.
const std::set<std::string>& wall_clock_columns() {
  static const std::set<std::string> s{"compute_ns"};
  return s;
}
/// Scored metrics from wall-clock measurements (status.json lateness, compute time): never compared.
const std::set<std::string>& wall_clock_metrics() {
  static const std::set<std::string> s{"lateness_p99_us", "lateness_max_us", "compute_ns_max"};
  return s;
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

bool cells_equal(const std::string& a, const std::string& b, double tol) {
  if (a == b) return true;
  if (tol <= 0.0 || a.empty() || b.empty()) return false;
  char* ea = nullptr;
  char* eb = nullptr;
  const double x = std::strtod(a.c_str(), &ea);
  const double y = std::strtod(b.c_str(), &eb);
  if (*ea != '\0' || *eb != '\0') return false;
  if (std::isnan(x) && std::isnan(y)) return true;
  return std::fabs(x - y) <= tol * std::max(1.0, std::fabs(x));
}

}  // namespace

std::optional<RecordDiff> compare_timeseries(const fs::path& a, const fs::path& b, double tolerance,
                                             std::uint64_t& rows, std::uint64_t& columns) {
  rows = columns = 0;
  std::ifstream fa(a), fb(b);
  if (!fa) return RecordDiff{a.string() + ": missing or unreadable"};
  if (!fb) return RecordDiff{b.string() + ": missing or unreadable"};
  std::string la, lb;
  std::getline(fa, la);
  std::getline(fb, lb);
  const std::vector<std::string> ha = split_csv(la), hb = split_csv(lb);
  if (ha != hb) return RecordDiff{"timeseries.csv header differs: '" + la + "' vs '" + lb + "'"};
  std::vector<bool> compared(ha.size());
  for (std::size_t c = 0; c < ha.size(); ++c) {
    compared[c] = wall_clock_columns().count(ha[c]) == 0;
    if (compared[c]) ++columns;
  }
  for (std::uint64_t row = 1;; ++row) {
    const bool ga = static_cast<bool>(std::getline(fa, la));
    const bool gb = static_cast<bool>(std::getline(fb, lb));
    if (!ga && !gb) break;
    if (ga != gb)
      return RecordDiff{"timeseries.csv: " + std::string(ga ? b.string() : a.string()) + " ends after " +
                        std::to_string(row - 1) + " rows, the other has more"};
    ++rows;
    const std::vector<std::string> ra = split_csv(la), rb = split_csv(lb);
    for (std::size_t c = 0; c < ha.size(); ++c) {
      if (!compared[c]) continue;
      const std::string& x = c < ra.size() ? ra[c] : std::string();
      const std::string& y = c < rb.size() ? rb[c] : std::string();
      if (!cells_equal(x, y, tolerance))
        return RecordDiff{"timeseries.csv row " + std::to_string(row) + " (t_s = " + (ra.empty() ? "" : ra[0]) +
                          ") column " + ha[c] + ": " + (x.empty() ? "(empty)" : x) + " vs " +
                          (y.empty() ? "(empty)" : y)};
    }
  }
  return std::nullopt;
}

std::optional<RecordDiff> compare_can_logs(const fs::path& a, const fs::path& b, std::uint64_t& frames) {
  frames = 0;
  // Per CAN id, the frames in order (the senders' interleaving on the bus is not part of the result).
  using Seq = std::map<std::uint32_t, std::vector<std::pair<std::uint64_t, hil_io::CanFrame>>>;
  const auto load = [](const fs::path& p, Seq& seq) -> std::string {
    try {
      hil_io::CandumpLogReader r(p.string());
      std::uint64_t line = 0;
      while (auto rec = r.next()) {
        ++line;
        const hil_io::CanFrame& f = rec->frame;
        seq[f.id | (f.extended ? hil_io::CanFrame::kExtendedFlag : 0U)].emplace_back(line, f);
      }
      if (r.malformed_lines() > 0) return p.string() + ": " + std::to_string(r.malformed_lines()) + " malformed line(s)";
    } catch (const std::exception& e) {
      return e.what();
    }
    return {};
  };
  Seq sa, sb;
  if (auto e = load(a, sa); !e.empty()) return RecordDiff{e};
  if (auto e = load(b, sb); !e.empty()) return RecordDiff{e};
  char idtxt[16];
  for (const auto& [id, va] : sa) {
    std::snprintf(idtxt, sizeof idtxt, "0x%03X", static_cast<unsigned>(id & 0x1FFFFFFFU));
    const auto it = sb.find(id);
    const std::size_t nb = it == sb.end() ? 0 : it->second.size();
    for (std::size_t i = 0; i < std::min(va.size(), nb); ++i) {
      ++frames;
      const auto& [line_b, fb] = it->second[i];
      if (!(va[i].second == fb)) {
        char ta[160], tb[160];
        (void)hil_io::format_can_frame(va[i].second, ta, sizeof ta);
        (void)hil_io::format_can_frame(fb, tb, sizeof tb);
        return RecordDiff{"can.log id " + std::string(idtxt) + " frame " + std::to_string(i + 1) + " (line " +
                          std::to_string(va[i].first) + " vs " + std::to_string(line_b) + "): " + ta + " vs " + tb};
      }
    }
    if (va.size() != nb)
      return RecordDiff{"can.log id " + std::string(idtxt) + ": " + std::to_string(va.size()) + " vs " +
                        std::to_string(nb) + " frames"};
  }
  for (const auto& [id, vb] : sb)
    if (sa.count(id) == 0) {
      std::snprintf(idtxt, sizeof idtxt, "0x%03X", static_cast<unsigned>(id & 0x1FFFFFFFU));
      return RecordDiff{"can.log id " + std::string(idtxt) + ": 0 vs " + std::to_string(vb.size()) + " frames"};
    }
  return std::nullopt;
}

namespace {

/// Verdict, certificate result and every scored metric except the wall-clock ones.
std::optional<RecordDiff> compare_scores(const fs::path& a, const fs::path& b, std::size_t& metrics) {
  metrics = 0;
  const reports::ScoredRun ra = reports::score_run(a), rb = reports::score_run(b);
  if (ra.verdict != rb.verdict)
    return RecordDiff{std::string("verdict: ") + reports::to_string(ra.verdict) + " vs " + reports::to_string(rb.verdict)};
  if (ra.certificate_result != rb.certificate_result)
    return RecordDiff{"certificate result: " + ra.certificate_result + " vs " + rb.certificate_result};
  const nlohmann::json ja = reports::to_json(ra), jb = reports::to_json(rb);
  const nlohmann::json ma = ja.value("metrics", nlohmann::json::object());
  const nlohmann::json mb = jb.value("metrics", nlohmann::json::object());
  for (const auto& [k, v] : ma.items()) {
    if (wall_clock_metrics().count(k) != 0) continue;
    ++metrics;
    const nlohmann::json w = mb.contains(k) ? mb[k] : nlohmann::json();
    if (v != w) return RecordDiff{"metric " + k + ": " + v.dump() + " vs " + w.dump()};
  }
  return std::nullopt;
}

std::vector<std::string> node_extra(const fs::path& log) {
  std::error_code ec;
  if (!fs::exists(log, ec)) return {};
  return node_args_from_log(log).extra;
}

}  // namespace

FullReplayResult replay_full(const fs::path& run_dir, const FullReplayOptions& o) {
  FullReplayResult res;
  RunRecord rec;
  if (auto err = load_run_record(run_dir, rec); !err.empty()) {
    res.error = err;
    return res;
  }
  if (auto err = replayable(rec, run_dir); !err.empty()) {
    res.error = err;
    return res;
  }
  if (rec.run.value("actuator", std::string("emulator")) == "external") {
    res.error = (run_dir / "run.json").string() + ": actuator 'external': the re-run needs the plant emulator";
    return res;
  }
  SlotConfig c;
  c.index = 0;
  c.domain_id = o.domain;
  c.partition = "finhil-replay-" + std::to_string(::getpid());
  c.can_uri = "udp://239.74.163.2:" + std::to_string(o.can_port) + "?iface=127.0.0.1";
  const std::string bin = o.bin_dir.empty() ? executable_dir() : o.bin_dir;
  c.plant_exe = (fs::path(bin) / "finhil-plant").string();
  c.controller_exe = (fs::path(bin) / "finhil-controller").string();
  c.startup_timeout_s = o.startup_timeout_s;
  try {
    c.plant_args = node_extra(run_dir / "logs" / "plant.log");
    c.controller_args = node_extra(run_dir / "logs" / "controller.log");
  } catch (const std::exception& e) {
    res.error = e.what();
    return res;
  }
  RunSpec spec = rec.spec;
  spec.plan.can_uri = c.can_uri;  // the re-run's own bus, not the recorded slot's
  fs::path base = o.out;
  const bool temp = base.empty();
  if (temp) base = fs::temp_directory_path() / ("finhil-replay-" + std::to_string(::getpid()));
  res.rerun_dir = base / spec.plan.suite / spec.plan.scenario / spec.plan.run_id;
  std::error_code ec;
  if (fs::weakly_canonical(res.rerun_dir, ec) == fs::weakly_canonical(run_dir, ec)) {
    res.error = res.rerun_dir.string() + ": --out would overwrite the recorded run";
    return res;
  }
  try {
    fs::create_directories(res.rerun_dir);
    RunSlot slot(c);
    const std::atomic<bool> stop{false};
    const SlotRunResult sr = slot.execute(spec, res.rerun_dir, stop);
    slot.shutdown();
    res.outcome = sr.outcome;
    if (sr.infrastructure_error) {
      res.error = "re-run: " + sr.outcome + ": " + sr.reason;
      if (temp) fs::remove_all(base, ec);
      return res;
    }
  } catch (const std::exception& e) {
    res.error = std::string("re-run: ") + e.what();
    if (temp) fs::remove_all(base, ec);
    return res;
  }
  const std::string recorded_outcome = rec.run.value("outcome", std::string());
  if (recorded_outcome != res.outcome) res.diffs.push_back({"outcome: " + recorded_outcome + " vs " + res.outcome});
  if (auto d = compare_timeseries(run_dir / "timeseries.csv", res.rerun_dir / "timeseries.csv", o.tolerance, res.rows,
                                  res.columns))
    res.diffs.push_back(*d);
  if (auto d = compare_can_logs(run_dir / "can.log", res.rerun_dir / "can.log", res.can_frames)) res.diffs.push_back(*d);
  if (auto d = compare_scores(run_dir, res.rerun_dir, res.metrics)) res.diffs.push_back(*d);
  res.exit = res.diffs.empty() ? ReplayExit::kIdentical : ReplayExit::kDiffers;
  if (temp) {
    fs::remove_all(base, ec);
    res.rerun_dir.clear();
  }
  return res;
}

void print(const FullReplayResult& r, const fs::path& run_dir, std::ostream& out) {
  if (r.exit == ReplayExit::kBadInput) {
    out << "finhil replay: " << r.error << "\n";
    return;
  }
  out << "finhil replay --full " << run_dir.string() << ": re-run " << r.outcome
      << (r.rerun_dir.empty() ? std::string(" (temporary record removed)") : " into " + r.rerun_dir.string()) << "\n";
  out << "  timeseries.csv: " << r.rows << " rows x " << r.columns << " columns compared (compute_ns excepted)\n";
  out << "  can.log: " << r.can_frames << " frames compared (payloads per CAN id, in order)\n";
  out << "  score: verdict, certificate result and " << r.metrics << " metrics compared (lateness, compute time excepted)\n";
  for (const auto& d : r.diffs) out << "  first difference: " << d.what << "\n";
  out << (r.exit == ReplayExit::kIdentical ? "identical\n" : "DIFFERS\n");
}

}  // namespace finhil::bench
