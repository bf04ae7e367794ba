// Orchestrator building blocks without nodes: plan conversion, records writer (read back by the reporter),
// sharding, stale-state cleanup, node processes, the passive CAN recorder.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "finhil/bench/can_recorder.hpp"
#include "finhil/bench/node_process.hpp"
#include "finhil/bench/orchestrator.hpp"
#include "finhil/bench/plan_msg.hpp"
#include "finhil/bench/records_writer.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "finhil/reports/records.hpp"
#include "finhil/reports/score.hpp"

namespace fs = std::filesystem;
namespace fb = finhil::bench;
using finhil::msg::TelemetrySample;
using finhil::msg::TruthSample;

namespace {

fs::path temp_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("finhil_orch_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fb::Suite paper() { return fb::load_suite(std::string(FINHIL_SOURCE_DIR) + "/scenarios/paper.yaml"); }
fb::Suite robustness() { return fb::load_suite(std::string(FINHIL_SOURCE_DIR) + "/scenarios/robustness.yaml"); }

}  // namespace

// ---------------------------------------------------------------- plan ⇄ msg
TEST(OrchPlan, EveryShippedRunRoundTripsThroughTheDdsMessage) {
  for (const auto& suite : {paper(), robustness()}) {
    for (const auto& r : suite.runs) {
      fb::Plan back = fb::from_msg(fb::to_msg(r.plan));
      fb::RunSpec a = r, b = r;
      b.plan = back;
      EXPECT_EQ(fb::to_json(a), fb::to_json(b)) << r.plan.run_id;
    }
  }
}

TEST(OrchPlan, FieldsLandInTheMessage) {
  fb::Suite s = robustness();
  const fb::RunSpec* flow = nullptr;
  const fb::RunSpec* can = nullptr;
  for (const auto& r : s.runs) {
    if (r.plan.scenario == "flow_steps") flow = &r;
    if (r.plan.scenario == "can_loss_5pct") can = &r;
  }
  ASSERT_TRUE(flow && can);
  const auto m = fb::to_msg(flow->plan);
  EXPECT_EQ(m.run_id(), flow->plan.run_id);
  EXPECT_EQ(m.reference().kind(), finhil::msg::REF_TABLE);
  EXPECT_EQ(m.reference().table_t_s().size(), flow->plan.reference.table_t_s.size());
  ASSERT_EQ(m.flow().size(), 3u);
  EXPECT_DOUBLE_EQ(m.flow()[1].u_mps(), 20.0);
  EXPECT_EQ(m.controller().name(), "robust_observer");
  const auto c = fb::to_msg(can->plan);
  EXPECT_EQ(c.time_mode(), finhil::msg::TIME_LOCKSTEP);  // faults in virtual time
  ASSERT_EQ(c.can_faults().size(), 1u);
  EXPECT_EQ(c.can_faults()[0].kind(), finhil::msg::CF_DROP);
  EXPECT_DOUBLE_EQ(c.can_faults()[0].probability(), 0.05);
  EXPECT_EQ(c.can_faults()[0].can_id(), fb::kAnyCanId);
}

// ---------------------------------------------------------------- records
namespace {
TruthSample truth(double t, double theta) {
  TruthSample s;
  s.t_s(t);
  s.theta_m(theta);
  s.omega_m(0.5);
  s.i_a(0.1);
  s.theta_L(theta * 0.01);
  s.omega_L(0.005);
  s.T_L(0.2);
  s.u_amp(1.0);
  s.u_c_applied(1.0);
  s.U(10.0);
  s.e_bound(0.3);
  s.saturated(false);
  return s;
}
TelemetrySample telem(double t, double xd) {
  TelemetrySample s;
  s.t_s(t);
  s.u_c(1.0);
  s.y_theta_m(xd);
  s.y_omega_m(std::numeric_limits<double>::quiet_NaN());
  s.xd1(xd);
  s.xd2(0.0);
  s.xd2_dot(0.0);
  s.rho(1.0);
  s.compute_ns(1234);
  return s;
}
}  // namespace

TEST(OrchRecords, TimeseriesMergesTruthAndTelemetryByTick) {
  std::vector<TruthSample> tr{truth(0.002, 0.2), truth(0.0, 0.0), truth(0.001, 0.1)};
  std::vector<TelemetrySample> te{telem(0.0, 0.0), telem(0.001, 0.1)};  // tick 2 missing
  const std::string csv = fb::timeseries_csv(tr, te, 1e-3);
  const auto t = finhil::reports::parse_csv(csv, "timeseries.csv");
  ASSERT_EQ(t.rows, 3u);
  EXPECT_EQ(t.names, fb::timeseries_columns());
  const auto& ts = *t.find("t_s");
  EXPECT_DOUBLE_EQ(ts[0], 0.0);
  EXPECT_DOUBLE_EQ(ts[2], 0.002);
  EXPECT_DOUBLE_EQ((*t.find("theta_m_rad"))[1], 0.1);
  EXPECT_TRUE(std::isnan((*t.find("y_omega_m_radps"))[0]));  // NaN → empty cell
  EXPECT_TRUE(std::isnan((*t.find("u_c_V"))[2]));            // no telemetry for tick 2
  EXPECT_DOUBLE_EQ((*t.find("e_true_V"))[0], 0.3);
  EXPECT_DOUBLE_EQ((*t.find("compute_ns"))[1], 1234.0);
  EXPECT_EQ(fb::distinct_ticks(tr, 1e-3, 3), 3u);
  EXPECT_EQ(fb::distinct_ticks(te, 1e-3, 3), 2u);
  // %.17g: round-trip exact
  std::vector<TruthSample> one{truth(0.0, 0.1 + 0.2)};
  const auto t2 = finhil::reports::parse_csv(fb::timeseries_csv(one, {}, 1e-3), "x");
  EXPECT_EQ((*t2.find("theta_m_rad"))[0], 0.1 + 0.2);
}

TEST(OrchRecords, WrittenRecordsAreCompleteAndScoreable) {
  const fs::path dir = temp_dir("records") / "run";
  fb::reset_run_dir(dir);
  fb::Suite s = paper();
  const fb::RunSpec& spec = s.runs[0];  // pid: no certificate
  fb::RunData d;
  const std::size_t n = static_cast<std::size_t>(std::llround(spec.plan.duration_s / spec.plan.control_period_s));
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * spec.plan.control_period_s;
    const double xd = 0.087 * std::sin(2 * M_PI * 3 * t);
    d.truth.push_back(truth(t, xd + 1e-4));
    d.telemetry.push_back(telem(t, xd));
  }
  d.design_json = R"({"controller": "pid", "certificate": {"kind": "none"}, "plant": {"gear_ratio": 0.01}})";
  finhil::msg::NodeStatus st;
  st.node_name("plant");
  st.role(finhil::msg::ROLE_PLANT);
  st.state(finhil::msg::NS_DONE);
  st.cycles(n);
  st.deadline_misses(0);
  d.status["plant"] = st;
  d.bus = fb::BusStats{};
  fb::RunOutcome o;
  o.outcome = "completed";
  o.wall_s = 0.5;
  fb::write_run_records(dir, spec, d, o, {{"plant", "hello\n"}});
  for (const char* f : {"plan.json", "design.json", "timeseries.csv", "status.json", "run.json", "logs/plant.log"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  const auto run = finhil::reports::read_json(dir / "run.json");
  EXPECT_EQ(run["outcome"], "completed");
  EXPECT_EQ(run["run_id"], spec.plan.run_id);
  const auto status = finhil::reports::read_json(dir / "status.json");
  EXPECT_EQ(status["nodes"][0]["state"], "done");
  EXPECT_EQ(status["nodes"][0]["cycles"], n);
  // the reporter reads what we wrote
  const auto scored = finhil::reports::score_run(dir);
  EXPECT_FALSE(scored.bad_records) << (scored.reasons.empty() ? "" : scored.reasons[0]);
  EXPECT_NE(scored.verdict, finhil::reports::Verdict::error) << (scored.reasons.empty() ? "" : scored.reasons[0]);
  EXPECT_EQ(scored.rows, n);
  EXPECT_NEAR(scored.metrics.rms_fin_error_deg, 1e-4 * 0.01 * 180 / M_PI, 1e-9);
  // resetting makes the directory incomplete at once and empties it
  fb::reset_run_dir(dir);
  EXPECT_FALSE(fs::exists(dir / "run.json"));
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(OrchRecords, ErrorRunIsScoredAsErrorNeverPass) {
  const fs::path dir = temp_dir("records_err") / "run";
  fb::reset_run_dir(dir);
  fb::Suite s = paper();
  fb::RunData d;
  d.stop_reasons = {"bench: controller node killed by signal 9 (KILL) during the run"};
  fb::RunOutcome o;
  o.outcome = "error";
  o.reason = "controller node killed by signal 9 (KILL) during the run";
  fb::write_run_records(dir, s.runs[0], d, o, {});
  const auto scored = finhil::reports::score_run(dir);
  EXPECT_EQ(scored.verdict, finhil::reports::Verdict::error);
  EXPECT_FALSE(scored.met_expect);
}

TEST(OrchRecords, BusStatsLockstepWindowsBySync) {
  std::vector<fb::FrameStamp> f;
  for (int k = 0; k < 200; ++k) {
    f.push_back({k * 1000, 111, true});
    f.push_back({k * 1000 + 1, (k < 100) ? 111U : 222U, false});
  }
  const auto s = fb::bus_stats(f, true, 0.2, 1e-3);
  EXPECT_EQ(s.frames, 400u);
  EXPECT_EQ(s.sync_frames, 200u);
  EXPECT_NEAR(s.load_percent, 100.0 * (200 * 111 + 100 * 111 + 100 * 222) / (0.2 * 1e6), 1e-9);
  EXPECT_NEAR(s.load_percent_max, 100.0 * (100 * 111 + 100 * 222) / (0.1 * 1e6), 1e-9);
  EXPECT_NEAR(s.frames_per_s, 2000.0, 1e-9);
}

TEST(OrchBusStats, RealTimeMeanCountsTheRecordedSpanNotOnlyTheRun) {
  // 0.5 s of pre-run traffic before a 1 s run, 1 frame of 100 bits per ms throughout: 10 % load, not 15 %
  std::vector<fb::FrameStamp> f;
  for (std::int64_t k = 0; k < 1500; ++k) f.push_back({k * 1'000'000, 100, false});
  const auto s = fb::bus_stats(f, false, 1.0, 1e-3);
  EXPECT_NEAR(s.load_percent, 100.0 * 1500 * 100 / (1.499 * 1e6), 1e-9);
  EXPECT_NEAR(s.frames_per_s, 1500 / 1.499, 1e-9);
  EXPECT_NEAR(s.load_percent_max, 100.0 * 100 * 100 / (0.1 * 1e6), 1e-9);
  // traffic that stopped early is still averaged over the run
  f.resize(200);
  EXPECT_NEAR(fb::bus_stats(f, false, 1.0, 1e-3).load_percent, 100.0 * 200 * 100 / 1e6, 1e-9);
}

// ---------------------------------------------------------------- sharding
TEST(OrchShard, ParseAndEnvironment) {
  EXPECT_EQ(fb::parse_shard("2/4").index, 2u);
  EXPECT_EQ(fb::parse_shard("2/4").count, 4u);
  for (const char* bad : {"0/4", "5/4", "2", "a/b", "2/0", "-1/3", "1/2x", "/3"})
    EXPECT_THROW((void)fb::parse_shard(bad), std::invalid_argument) << bad;
  std::map<std::string, std::string> env;
  auto get = [&](const char* k) -> const char* {
    auto it = env.find(k);
    return it == env.end() ? nullptr : it->second.c_str();
  };
  EXPECT_FALSE(fb::shard_from_env(get).has_value());
  env = {{"CI_NODE_INDEX", "3"}, {"CI_NODE_TOTAL", "3"}};
  EXPECT_EQ(fb::shard_from_env(get)->index, 3u);
  env = {{"SLURM_ARRAY_TASK_ID", "0"}, {"SLURM_ARRAY_TASK_COUNT", "2"}};
  EXPECT_EQ(fb::shard_from_env(get)->index, 1u);
  env = {{"SLURM_ARRAY_TASK_ID", "6"}, {"SLURM_ARRAY_TASK_COUNT", "2"}, {"SLURM_ARRAY_TASK_MIN", "5"}};
  EXPECT_EQ(fb::shard_from_env(get)->index, 2u);
  env = {{"SLURM_ARRAY_TASK_ID", "9"}, {"SLURM_ARRAY_TASK_COUNT", "2"}};
  EXPECT_THROW((void)fb::shard_from_env(get), std::invalid_argument);
  env = {{"CI_NODE_INDEX", "x"}, {"CI_NODE_TOTAL", "2"}};
  EXPECT_THROW((void)fb::shard_from_env(get), std::invalid_argument);
}

TEST(OrchShard, SplitIsAPartitionDeterministicAndBalanced) {
  std::vector<fb::Suite> suites{paper(), robustness()};
  const auto all = fb::all_runs(suites);
  ASSERT_EQ(all.size(), suites[0].runs.size() + suites[1].runs.size());
  for (std::size_t n : {1u, 2u, 3u, 5u}) {
    std::multiset<std::pair<std::size_t, std::size_t>> seen;
    std::vector<double> load;
    for (std::size_t i = 1; i <= n; ++i) {
      const auto a = fb::select_shard(suites, all, {i, n});
      const auto b = fb::select_shard(suites, all, {i, n});
      ASSERT_EQ(a.size(), b.size());
      double sum = 0;
      for (std::size_t k = 0; k < a.size(); ++k) {
        EXPECT_EQ(a[k].suite, b[k].suite);
        EXPECT_EQ(a[k].run, b[k].run);
        seen.insert({a[k].suite, a[k].run});
        sum += suites[a[k].suite].runs[a[k].run].plan.duration_s;
      }
      load.push_back(sum);
    }
    EXPECT_EQ(seen.size(), all.size()) << n;  // every run exactly once
    for (const auto& r : all) EXPECT_EQ(seen.count({r.suite, r.run}), 1u);
    const auto [mn, mx] = std::minmax_element(load.begin(), load.end());
    EXPECT_LE(*mx - *mn, 2.0 + 0.5) << "shards of " << n << " unbalanced";
  }
}

// ---------------------------------------------------------------- node processes
TEST(OrchProcess, OutputExitCodeAndSignal) {
  {
    fb::NodeProcess p({"t", "/bin/sh", {"-c", "echo out; echo err >&2; exit 3"}});
    for (int i = 0; i < 500 && p.running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    EXPECT_FALSE(p.running());
    EXPECT_EQ(p.exit_code().value_or(-1), 3);
    EXPECT_EQ(p.exit_description(), "exited with code 3");
    const std::string log = p.take_log();
    EXPECT_NE(log.find("out\n"), std::string::npos);
    EXPECT_NE(log.find("err\n"), std::string::npos);
  }
  {
    fb::NodeProcess p({"t", "/bin/sleep", {"30"}});
    EXPECT_TRUE(p.running());
    ::kill(p.pid(), SIGKILL);
    for (int i = 0; i < 500 && p.running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    EXPECT_NE(p.exit_description().find("signal 9"), std::string::npos);
  }
  {
    const auto t0 = std::chrono::steady_clock::now();
    fb::NodeProcess p({"t", "/bin/sleep", {"30"}});
    p.stop();  // SIGTERM ends sleep
    EXPECT_FALSE(p.running());
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
  }
  try {
    fb::NodeProcess p({"plant", "/nonexistent/finhil-plant", {}});
    FAIL() << "spawned a missing executable";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/finhil-plant' not found"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------- CAN recorder
TEST(OrchCan, RecorderWritesEveryFrameAsCandumpAndNeverSends) {
  const fs::path dir = temp_dir("can");
  const std::string uri = "udp://239.74.163.2:" + std::to_string(44000 + (::getpid() % 500)) + "?iface=127.0.0.1";
  std::unique_ptr<fb::CanRecorder> rec;
  try {
    rec = std::make_unique<fb::CanRecorder>(uri, dir);
  } catch (const std::exception& e) {
    GTEST_SKIP() << "udp multicast on loopback unavailable: " << e.what();
  }
  auto tx = finhil::hil_io::open_bus(uri);
  std::vector<finhil::hil_io::CanFrame> sent;
  for (std::uint32_t k = 0; k < 50; ++k) {
    finhil::hil_io::CanFrame f;
    f.id = k % 2 ? 0x181 : 0x080;
    f.dlc = 8;
    for (std::uint8_t b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(k + b);
    ASSERT_EQ(tx->send(f), finhil::hil_io::SendResult::kOk);
    sent.push_back(f);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  for (int i = 0; i < 200 && rec->frames() < sent.size(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const auto stats = rec->finish(dir / "can.log", true, 0.025, 1e-3);
  EXPECT_EQ(stats.frames, sent.size());
  EXPECT_EQ(stats.sync_frames, 25u);
  EXPECT_GT(stats.load_percent, 0.0);
  finhil::hil_io::CandumpLogReader reader((dir / "can.log").string());
  std::size_t i = 0;
  while (auto r = reader.next()) {
    ASSERT_LT(i, sent.size());
    EXPECT_EQ(r->frame, sent[i]) << i;
    EXPECT_EQ(r->interface_name, "vcan0");
    ++i;
  }
  EXPECT_EQ(i, sent.size());
  EXPECT_EQ(reader.malformed_lines(), 0u);
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().rfind(".can.log.rec", 0), std::string::npos);
}
