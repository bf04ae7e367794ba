// finhil replay (bench/replay.hpp) on runs recorded here through the bench (real finhil-plant and
// finhil-controller processes, DDS domain 100, udp CAN port 45800): the controller replay of each built-in
// controller is identical, a changed parameter and a tampered frame give their first differing tick, the full
// replay (domain 101, port 45801) is identical, lockstep can.log is on simulated time, bad input exits 2.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "finhil/bench/orchestrator.hpp"
#include "finhil/bench/replay.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "finhil/hil_io/codec.hpp"

namespace fs = std::filesystem;
namespace fb = finhil::bench;
namespace hio = finhil::hil_io;

namespace {

constexpr double kDuration = 0.5;
constexpr double kPeriod = 1e-3;
constexpr std::uint64_t kTicks = 500;

fs::path g_root;                          // this process's copies
std::map<std::string, fs::path> g_runs;  // controller name → run directory

fs::path run_of(const std::string& controller) {
  const auto it = g_runs.find(controller);
  return it == g_runs.end() ? fs::path() : it->second;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int g_lock = -1;  // shared lock on the records while this process reads them

/// The recorded runs, shared by the test processes (CTest runs each test as its own process, maybe in
/// parallel): recorded once per build of the nodes under an exclusive file lock, in FINHIL_REPLAY_RECORDS, then
/// read under a shared one (a process that must record again waits for the readers).
void record_runs() {
  const fs::path records = FINHIL_REPLAY_RECORDS;
  fs::create_directories(records);
  const int lock = ::open((records / ".lock").c_str(), O_CREAT | O_RDWR, 0644);
  ASSERT_GE(lock, 0);
  g_lock = lock;
  ASSERT_EQ(::flock(lock, LOCK_EX), 0);
  std::ostringstream build;  // the nodes the records were made with
  for (const char* exe : {"finhil-plant", "finhil-controller", "finhil"})
    build << fs::last_write_time(fs::path(FINHIL_BIN_DIR) / exe).time_since_epoch().count() << " ";
  const fs::path out = records / "out";
  if (read(records / "build.txt") != build.str()) {
    fs::remove_all(out);
    fs::remove(records / "build.txt");
    const std::string card = std::string(FINHIL_SOURCE_DIR) + "/config/plant/reference_fin.yaml";
    std::ofstream y(records / "suite.yaml");
    y << "suite: replay\ndescription: one short lockstep run per built-in controller\n"
      << "defaults:\n  plant: {card: " << card << "}\n  duration_s: " << kDuration << "\n  settle_time_s: 0.25\n"
      << "  time_mode: lockstep\n  control_period_s: " << kPeriod << "\n"
      << "  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}\n"
      << "scenarios:\n"
      << "  - {name: r_pid, controller: {name: pid}}\n"
      << "  - {name: r_output, controller: {name: robust_output, params: {C1: 0.2}}}\n"
      << "  - {name: r_observer, controller: {name: robust_observer, params: {observer_placement: butterworth, "
         "observer_radius: 200}}}\n"
      << "  - {name: r_full, controller: {name: robust_full_state}}\n";
    y.close();
    fb::BenchOptions o;
    o.suites = {(records / "suite.yaml").string()};
    o.out = out;
    o.domain = 100;
    o.can_port = 45800;
    o.bin_dir = FINHIL_BIN_DIR;
    o.progress = fb::ProgressMode::kQuiet;
    o.no_mcap = true;
    o.formats = "json";
    std::ostringstream sout, serr;
    const int rc = fb::run_bench(o, sout, serr);
    ASSERT_EQ(rc, 0) << serr.str();
    std::ofstream(records / "build.txt") << build.str();
  }
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    if (e.path().filename() != "plan.json") continue;
    const auto plan = nlohmann::json::parse(read(e.path()));
    g_runs[plan["controller"]["name"].get<std::string>()] = e.path().parent_path();
  }
  ASSERT_EQ(::flock(lock, LOCK_SH), 0);
}

class Replay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    g_root = fs::temp_directory_path() / ("finhil_replay_" + std::to_string(::getpid()));
    fs::remove_all(g_root);
    fs::create_directories(g_root);
    record_runs();
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(g_root, ec);
    if (g_lock >= 0) ::close(g_lock);
  }
  void SetUp() override {
    if (g_runs.size() != 4) GTEST_FAIL() << "the bench recorded " << g_runs.size() << " of 4 runs";
  }
};

/// A copy of a recorded run to tamper with.
fs::path copy_run(const fs::path& run, const std::string& name) {
  const fs::path d = g_root / "copies" / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  fs::copy(run, d, fs::copy_options::recursive);
  return d;
}

int finhil_cli(const std::string& args) {
  const int st = std::system((std::string(FINHIL_EXE) + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace

TEST_F(Replay, ControllerReplayOfEachBuiltinIsIdenticalBitForBit) {
  for (const std::string c : {"pid", "robust_output", "robust_observer", "robust_full_state"}) {
    const fb::ControllerReplayResult r = fb::replay_controller(run_of(c), {});
    EXPECT_EQ(r.exit, fb::ReplayExit::kIdentical) << c << ": " << r.error;
    EXPECT_EQ(r.ticks_compared, kTicks) << c;
    EXPECT_EQ(r.identical, kTicks) << c;
    EXPECT_FALSE(r.first_diff.has_value()) << c << " tick " << r.first_diff->tick;
    EXPECT_EQ(r.design_diff, "") << c;
    EXPECT_EQ(r.controller, c);
    EXPECT_EQ(r.closing_compared, 3u) << c;
    EXPECT_EQ(r.closing_identical, 3u) << c;
  }
}

TEST_F(Replay, ChangedParameterShowsTheFirstDifferingTick) {
  fb::ControllerReplayOptions o;
  o.params = {{"bandwidth", "160"}};
  const fb::ControllerReplayResult r = fb::replay_controller(run_of("robust_full_state"), o);
  ASSERT_EQ(r.exit, fb::ReplayExit::kDiffers) << r.error;
  EXPECT_NE(r.design_diff, "");
  ASSERT_TRUE(r.first_diff.has_value());
  EXPECT_EQ(r.first_diff->tick, 0u);  // a different gain acts from the first command on
  ASSERT_TRUE(r.first_diff->recorded_present);
  hio::AmplifierCommand rec, rep;
  ASSERT_EQ(hio::decode(r.first_diff->recorded, rec), hio::DecodeStatus::kOk);
  ASSERT_EQ(hio::decode(r.first_diff->replayed, rep), hio::DecodeStatus::kOk);
  EXPECT_EQ(rec.tick, rep.tick);
  EXPECT_EQ(rec.counter, rep.counter);  // same E2E state: only the command differs
  EXPECT_NE(rec.u_c_V, rep.u_c_V);
  EXPECT_LT(r.identical, kTicks);
  // The PID's gain too (another design path)
  fb::ControllerReplayOptions p;
  p.params = {{"kp", "5.0"}};  // recorded design: kp = 4.678619826
  const fb::ControllerReplayResult q = fb::replay_controller(run_of("pid"), p);
  EXPECT_EQ(q.exit, fb::ReplayExit::kDiffers) << q.error;
  EXPECT_NE(q.design_diff, "");
  // A refused design is bad input naming the parameter
  fb::ControllerReplayOptions bad;
  bad.params = {{"bandwidth", "-1"}};
  const fb::ControllerReplayResult z = fb::replay_controller(run_of("robust_full_state"), bad);
  EXPECT_EQ(z.exit, fb::ReplayExit::kBadInput);
  EXPECT_NE(z.error.find("bandwidth"), std::string::npos) << z.error;
}

TEST_F(Replay, OneTamperedRecordedCommandIsTheFirstDifferenceAndOnlyOne) {
  const fs::path d = copy_run(run_of("robust_output"), "tampered");
  // Flip the lowest u_c bit of the AMP_CMD answering tick 321 (the CRC no longer matches either).
  std::ifstream in(d / "can.log");
  std::ostringstream out;
  std::string line;
  int changed = 0;
  while (std::getline(in, line)) {
    auto rec = hio::parse_candump_line(line);
    hio::AmplifierCommand a;
    if (rec && rec->frame.id == hio::can_id::kAmplifierCommand && hio::decode(rec->frame, a) == hio::DecodeStatus::kOk &&
        a.tick == 321 && changed == 0) {
      rec->frame.data[4] ^= 0x01U;
      char text[160];
      (void)hio::format_can_frame(rec->frame, text, sizeof text);
      line = line.substr(0, line.find(' ', line.find(')') + 2) + 1) + text;
      ++changed;
    }
    out << line << "\n";
  }
  in.close();
  ASSERT_EQ(changed, 1);
  std::ofstream(d / "can.log") << out.str();
  const fb::ControllerReplayResult r = fb::replay_controller(d, {});
  ASSERT_EQ(r.exit, fb::ReplayExit::kDiffers) << r.error;
  ASSERT_TRUE(r.first_diff.has_value());
  EXPECT_EQ(r.first_diff->tick, 321u);
  EXPECT_EQ(r.identical, kTicks - 1);
  std::ostringstream text;
  fb::print(r, d, text);
  EXPECT_NE(text.str().find("first differing tick: 321"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find(" V, enable 1"), std::string::npos) << text.str();  // decoded to volts
  // --full's can.log comparison names the same frame: the 322nd AMP_CMD (tick 0 is the first).
  std::uint64_t frames = 0;
  const auto cd = fb::compare_can_logs(run_of("robust_output") / "can.log", d / "can.log", frames);
  ASSERT_TRUE(cd.has_value());
  EXPECT_NE(cd->what.find("id 0x101 frame 322 "), std::string::npos) << cd->what;
}

TEST(ReplayCompare, TimeseriesToleranceAndWallClockColumns) {
  const fs::path d = fs::temp_directory_path() / ("finhil_replay_csv_" + std::to_string(::getpid()));
  fs::create_directories(d);
  std::ofstream(d / "a.csv") << "t_s,u_c_V,compute_ns\n0,1.0,100\n0.001,2.5,200\n";
  std::ofstream(d / "b.csv") << "t_s,u_c_V,compute_ns\n0,1.0,999\n0.001,2.5000000001,7\n";
  std::uint64_t rows = 0, cols = 0;
  const auto exact = fb::compare_timeseries(d / "a.csv", d / "b.csv", 0.0, rows, cols);
  ASSERT_TRUE(exact.has_value());
  EXPECT_NE(exact->what.find("row 2 (t_s = 0.001) column u_c_V: 2.5 vs 2.5000000001"), std::string::npos) << exact->what;
  EXPECT_EQ(cols, 2u);  // compute_ns (wall time) is not compared
  EXPECT_FALSE(fb::compare_timeseries(d / "a.csv", d / "b.csv", 1e-9, rows, cols).has_value());
  EXPECT_EQ(rows, 2u);
  EXPECT_TRUE(fb::compare_timeseries(d / "a.csv", d / "b.csv", 1e-12, rows, cols).has_value());
  std::ofstream(d / "c.csv") << "t_s,u_c_V,compute_ns\n0,1.0,100\n";
  const auto shorter = fb::compare_timeseries(d / "a.csv", d / "c.csv", 0.0, rows, cols);
  ASSERT_TRUE(shorter.has_value());
  EXPECT_NE(shorter->what.find("ends after 1 rows"), std::string::npos) << shorter->what;
  fs::remove_all(d);
}

TEST_F(Replay, FullReplayOfARecordedRunIsIdentical) {
  fb::FullReplayOptions o;
  o.domain = 101;
  o.can_port = 45801;
  o.bin_dir = FINHIL_BIN_DIR;
  o.out = g_root / "rerun";
  const fb::FullReplayResult r = fb::replay_full(run_of("robust_observer"), o);
  std::ostringstream text;
  fb::print(r, run_of("robust_observer"), text);
  ASSERT_EQ(r.exit, fb::ReplayExit::kIdentical) << r.error << "\n" << text.str();
  EXPECT_EQ(r.outcome, "completed");
  EXPECT_EQ(r.rows, kTicks);
  EXPECT_GT(r.columns, 20u);
  EXPECT_GT(r.can_frames, 4 * kTicks);
  EXPECT_GT(r.metrics, 5u);
  EXPECT_TRUE(fs::exists(r.rerun_dir / "run.json"));
  // The comparison itself finds a changed cell.
  const fs::path d = copy_run(r.rerun_dir, "changed_cell");
  std::string csv = read(d / "timeseries.csv");
  const auto row3 = csv.find('\n', csv.find('\n', csv.find('\n') + 1) + 1) + 1;  // start of data row 3
  csv.insert(csv.find(',', row3) + 1, "7");                                      // column 2 of row 3
  std::ofstream(d / "timeseries.csv") << csv;
  std::uint64_t rows = 0, cols = 0;
  const auto diff = fb::compare_timeseries(run_of("robust_observer") / "timeseries.csv", d / "timeseries.csv", 0.0,
                                           rows, cols);
  ASSERT_TRUE(diff.has_value());
  EXPECT_NE(diff->what.find("row 3"), std::string::npos) << diff->what;
  EXPECT_NE(diff->what.find("theta_d_m_rad"), std::string::npos) << diff->what;
}

TEST_F(Replay, LockstepCanLogIsOnSimulatedTimeAndTheWallClockIsKept) {
  for (const auto& [c, run] : g_runs) {
    hio::CandumpLogReader sim((run / "can.log").string());
    hio::CandumpLogReader wall((run / "can.wall.log").string());
    std::int64_t first = -1, last = 0, prev = 0;
    std::uint64_t n = 0;
    while (auto s = sim.next()) {
      auto w = wall.next();
      ASSERT_TRUE(w.has_value()) << c << ": can.wall.log shorter than can.log";
      EXPECT_EQ(s->frame, w->frame) << c << " line " << n + 1;  // the same frames, other clock
      if (first < 0) first = s->frame.timestamp_ns;
      EXPECT_GE(s->frame.timestamp_ns, prev) << c << " line " << n + 1;
      prev = last = s->frame.timestamp_ns;
      EXPECT_GT(w->frame.timestamp_ns, 1'000'000'000LL * 1'000'000'000LL) << c;  // CLOCK_REALTIME (after 2001)
      ++n;
    }
    EXPECT_FALSE(wall.next().has_value()) << c;
    EXPECT_EQ(sim.malformed_lines(), 0u);
    EXPECT_EQ(first % 1'000'000'000LL, 0) << c;  // the run's start epoch, a whole second
    EXPECT_GT(first, 1'000'000'000LL * 1'000'000'000LL) << c;
    const double span = static_cast<double>(last - first) * 1e-9;
    EXPECT_LE(std::fabs(span - kDuration), kPeriod + 1e-9) << c << ": span " << span << " s";
    EXPECT_GT(n, 4 * kTicks) << c;
  }
  // python-can (the readers of the ecosystem) reads it with these stamps.
  const fs::path log = run_of("pid") / "can.log";
  const std::string py = "/usr/bin/python3 -c \"import can,sys; m=list(can.LogReader(sys.argv[1])); "
                         "sys.exit(0 if len(m) > 2000 and m[0].timestamp % 1 == 0 and abs(m[-1].timestamp - m[0].timestamp - 0.499) < 1e-6 "
                         "else 1)\" " + log.string();
  const int st = std::system(py.c_str());
  ASSERT_TRUE(WIFEXITED(st));
  if (WEXITSTATUS(st) == 2 || WEXITSTATUS(st) == 127) GTEST_SKIP() << "python-can not installed";
  EXPECT_EQ(WEXITSTATUS(st), 0) << "python-can did not read " << log;
}

TEST_F(Replay, BadInputExitsTwoNamingTheFile) {
  const fb::ControllerReplayResult none = fb::replay_controller(g_root / "no_such_run", {});
  EXPECT_EQ(none.exit, fb::ReplayExit::kBadInput);
  EXPECT_NE(none.error.find("no_such_run"), std::string::npos) << none.error;

  const fs::path no_plan = copy_run(run_of("pid"), "no_plan");
  fs::remove(no_plan / "plan.json");
  const fb::ControllerReplayResult a = fb::replay_controller(no_plan, {});
  EXPECT_EQ(a.exit, fb::ReplayExit::kBadInput);
  EXPECT_NE(a.error.find((no_plan / "plan.json").string()), std::string::npos) << a.error;

  const fs::path bad_log = copy_run(run_of("pid"), "bad_log");
  std::ofstream(bad_log / "can.log", std::ios::app) << "this is not candump\n";
  const fb::ControllerReplayResult b = fb::replay_controller(bad_log, {});
  EXPECT_EQ(b.exit, fb::ReplayExit::kBadInput);
  EXPECT_NE(b.error.find("can.log: 1 malformed line"), std::string::npos) << b.error;

  const fs::path ext = copy_run(run_of("pid"), "external");
  auto run = nlohmann::json::parse(read(ext / "run.json"));
  run["controller_kind"] = "external";
  std::ofstream(ext / "run.json") << run.dump();
  const fb::ControllerReplayResult e = fb::replay_controller(ext, {});
  EXPECT_EQ(e.exit, fb::ReplayExit::kBadInput);
  EXPECT_NE(e.error.find("controller_kind 'external'"), std::string::npos) << e.error;
  const fb::FullReplayResult ef = fb::replay_full(ext, {});
  EXPECT_EQ(ef.exit, fb::ReplayExit::kBadInput);

  const fs::path rt = copy_run(run_of("pid"), "realtime");
  auto plan = nlohmann::json::parse(read(rt / "plan.json"));
  plan["time_mode"] = "realtime";
  std::ofstream(rt / "plan.json") << plan.dump();
  const fb::ControllerReplayResult t = fb::replay_controller(rt, {});
  EXPECT_EQ(t.exit, fb::ReplayExit::kBadInput);
  EXPECT_NE(t.error.find("time_mode 'realtime'"), std::string::npos) << t.error;

  // The CLI's exit codes: 2 bad input, 0 identical, 1 differs.
  EXPECT_EQ(finhil_cli("replay " + no_plan.string() + " --controller"), 2);
  EXPECT_EQ(finhil_cli("replay " + run_of("pid").string()), 2);  // neither --controller nor --full
  EXPECT_EQ(finhil_cli("replay " + run_of("pid").string() + " --controller"), 0);
  EXPECT_EQ(finhil_cli("replay " + run_of("robust_full_state").string() + " --controller --param bandwidth=160"), 1);
}

TEST(ReplayNodeArgs, TheNodeOptionsOfTheBenchsStartLine) {
  const fs::path d = fs::temp_directory_path() / ("finhil_replay_args_" + std::to_string(::getpid()));
  fs::create_directories(d);
  std::ofstream(d / "started.log")
      << "# finhil bench: started /b/finhil-controller --domain 7 --partition p --node-name controller --dds-profile "
         "x.xml --once --safety i_max_A=3,watchdog_s=0.1 --safety-sensors declared --pot-source angle (pid 42)\n"
      << "controller: ready\n";
  const fb::NodeArgs a = fb::node_args_from_log(d / "started.log");
  EXPECT_TRUE(a.from_log);
  EXPECT_FALSE(a.pot_from_counts);
  EXPECT_FALSE(a.safety_sensors_from_card);
  EXPECT_EQ(a.safety_kv, "i_max_A=3,watchdog_s=0.1");
  const std::vector<std::string> extra{"--safety", "i_max_A=3,watchdog_s=0.1", "--safety-sensors", "declared",
                                       "--pot-source", "angle"};
  EXPECT_EQ(a.extra, extra);  // the slot's own options (domain, partition, name, profile, --once) are not kept
  std::ofstream(d / "later.log") << "controller: command ARM run r-000\n";
  const fb::NodeArgs b = fb::node_args_from_log(d / "later.log");  // a long-lived node's later run
  EXPECT_FALSE(b.from_log);
  EXPECT_TRUE(b.pot_from_counts);
  EXPECT_TRUE(b.safety_kv.empty());
  std::ofstream(d / "bad.log") << "# finhil bench: started /b/finhil-controller --pot-source sideways (pid 1)\n";
  EXPECT_THROW((void)fb::node_args_from_log(d / "bad.log"), std::runtime_error);
  fs::remove_all(d);
}
