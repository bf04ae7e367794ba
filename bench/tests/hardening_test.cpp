// Regression tests for bad input that once escaped --out, hung, crashed or killed (docs/reliability.md): names,
// file references, temporary files, the nodes file, stale-run cleanup, run caps, bounds, bus URIs, options.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "finhil/bench/orchestrator.hpp"
#include "finhil/bench/out_dir.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/reports/atomic_file.hpp"
#include "scenario_test_util.hpp"

namespace finhil::bench::test {
namespace {

const std::string kHead = R"(suite: hard
defaults:
  plant: {card: card.yaml}
  controller: {name: pid}
  duration_s: 2.0
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
scenarios:
)";

// The diagnostics of loading `text` as suite.yaml in `dir` (empty: accepted).
std::string rejection(const TempSuiteDir& dir, const std::string& text, const LoadOptions& o = {}) {
  const std::string path = dir.write("suite.yaml", text);
  try {
    (void)load_suite(path, o);
    return {};
  } catch (const ScenarioError& e) {
    return e.what();
  }
}

TEST(HardNames, SuiteAndScenarioNamesAreDirectoryNames) {
  TempSuiteDir d;
  for (const std::string& bad : std::vector<std::string>{"..", ".", "/etc", "../../x", "a/b", "a..b", std::string(101, 'a'), "tab\there", "-x"}) {
    std::string head = kHead;
    head.replace(head.find("hard"), 4, "\"" + (bad == "tab\there" ? std::string("tab\\there") : bad) + "\"");
    const std::string why = rejection(d, head + "  - name: a\n");
    EXPECT_NE(why.find("suite: got"), std::string::npos) << bad << ": " << why;
    EXPECT_NE(why.find("a suite name"), std::string::npos) << bad;
  }
  const std::string long_name(300, 'n');
  const std::string why = rejection(d, kHead + "  - name: " + long_name + "\n");
  EXPECT_NE(why.find("300 bytes (at most 100)"), std::string::npos) << why;
  EXPECT_NE(rejection(d, kHead + "  - name: \"../../x\"\n").find("a scenario name"), std::string::npos);
  EXPECT_EQ(rejection(d, kHead + "  - name: ok.name-1_b\n"), "");
  EXPECT_EQ(name_problem("ok.name-1_b"), "");
  EXPECT_NE(name_problem(".."), "");
}

TEST(HardFiles, ReferencesStayInsideTheSuiteTree) {
  TempSuiteDir d;
  const std::string suite = kHead + "  - name: a\n    reference: {kind: piecewise, axis: fin, file: ../../../../../etc/passwd}\n";
  const std::string why = rejection(d, suite);
  EXPECT_NE(why.find("inside the suite's directory tree"), std::string::npos) << why;
  EXPECT_EQ(why.find("root:"), std::string::npos) << "the referenced file's content is echoed: " << why;
  // --allow-outside /etc lets it be read (and then its header is wrong, which is a different message)
  LoadOptions o;
  o.allow_outside = {"/etc"};
  const std::string why2 = rejection(d, suite, o);
  EXPECT_EQ(why2.find("inside the suite's directory tree"), std::string::npos) << why2;
  EXPECT_NE(why2.find("header"), std::string::npos) << why2;
  // a symlink inside the tree that points out of it is outside
  fs::create_symlink("/etc/hostname", d.dir() / "link.csv");
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    reference: {kind: piecewise, axis: fin, file: link.csv}\n")
                .find("inside the suite's directory tree"),
            std::string::npos);
}

TEST(HardFiles, OnlyRegularFilesUpToTheCap) {
  TempSuiteDir d;
  const fs::path fifo = d.dir() / "fifo.csv";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // A FIFO without a writer used to block the loader forever; it is refused at once.
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    reference: {kind: piecewise, axis: fin, file: fifo.csv}\n")
                .find("not a regular file"),
            std::string::npos);
  const fs::path big = d.dir() / "big.csv";
  { std::ofstream(big) << "t_s,value_deg\n"; }
  fs::resize_file(big, kMaxInputFileBytes + 1);  // sparse: no disk used
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    reference: {kind: piecewise, axis: fin, file: big.csv}\n")
                .find("larger than the 64 MiB limit"),
            std::string::npos);
  fs::create_symlink("/dev/zero", d.dir() / "zero.yaml");
  LoadOptions o;
  o.allow_outside = {"/dev"};
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    plant: {card: zero.yaml}\n", o).find("not a regular file"),
            std::string::npos);
}

TEST(HardYaml, NulBytesAndAliasBombsAreRefused) {
  TempSuiteDir d;
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    description: \"x\\0y\"\n").find("without NUL bytes"),
            std::string::npos);
  std::string bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 8; ++i) {
    bomb += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) bomb += std::string(k ? ", " : "") + "*a" + std::to_string(i - 1);
    bomb += "]\n";
  }
  EXPECT_NE(rejection(d, bomb).find("nodes (aliases expanded)"), std::string::npos);
}

TEST(HardLimits, TotalRunsAreCappedBeforeExpansion) {
  TempSuiteDir d;
  std::string text = kHead;
  for (int s = 0; s < 100; ++s)  // 100 x 10000 = 10^6 runs: each sweep within its own cap, the total not
    text += "  - name: s" + std::to_string(s) +
            "\n    sweep: {monte_carlo: {samples: 10000, seed: 1, vary: {U: {uniform: [0, 1]}}}}\n";
  const std::string why = rejection(d, text);
  EXPECT_NE(why.find("1000000 runs"), std::string::npos) << why;
  EXPECT_NE(why.find("--max-runs"), std::string::npos) << why;
  std::string few = kHead;
  for (int s = 0; s < 3; ++s)
    few += "  - name: s" + std::to_string(s) + "\n    sweep: {monte_carlo: {samples: 100, vary: {U: {uniform: [0, 1]}}}}\n";
  LoadOptions o;
  o.max_runs = 299;
  EXPECT_NE(rejection(d, few, o).find("300 runs"), std::string::npos);
  o.max_runs = 300;
  EXPECT_EQ(rejection(d, few, o), "");
}

TEST(HardLimits, DurationsDelaysAndPeriodsWithinTheNodeLimits) {
  TempSuiteDir d;
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    start_delay_s: 1e9\n").find("a start delay in [0, 600] s"),
            std::string::npos);
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    duration_s: 90000\n").find("a duration in (0, 86400] s"),
            std::string::npos);
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    watchdog_s: 100\n").find("a watchdog in (0, 10] s"),
            std::string::npos);
  // 1.01 ms is 50.5 plant steps of 20 us: the plant node rejects it, so `check` does
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    control_period_s: 0.00101\n").find("not a multiple of the plant step"),
            std::string::npos);
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    sweep: {grid: {plant.dt: [2.0e-5, 3.0e-5]}}\n")
                .find("not a multiple of the plant step"),
            std::string::npos);
}

TEST(HardBus, CanUriSchemeAndLoopback) {
  TempSuiteDir d;
  EXPECT_NE(rejection(d, kHead + "  - name: a\n    can_uri: bogus://x\n").find("a bus URI"), std::string::npos);
  const std::string lan = kHead + "  - name: a\n    can_uri: \"udp://239.74.163.2:45841?iface=10.1.2.3\"\n";
  EXPECT_NE(rejection(d, lan).find("--allow-network"), std::string::npos);
  LoadOptions o;
  o.allow_network = true;
  EXPECT_EQ(rejection(d, lan, o), "");
  EXPECT_EQ(rejection(d, kHead + "  - name: a\n    can_uri: \"udp://239.74.163.2:45841?iface=127.0.0.1\"\n"), "");
}

// ---------------------------------------------------------------- output directory
TEST(HardOut, AtomicWritesNeverFollowPlantedSymlinks) {
  TempSuiteDir d;
  const fs::path out = d.dir() / "out";
  fs::create_directories(out);
  const fs::path victim = d.dir() / "victim.txt";
  std::ofstream(victim) << "precious";
  fs::create_symlink(victim, out / "report.json");
  for (int i = 0; i < 4; ++i) fs::create_symlink(victim, out / (".report.json.tmp." + std::to_string(::getpid()) + "." + std::to_string(i)));
  reports::write_file_atomic(out / "report.json", std::string("{}"));
  std::ifstream v(victim);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(v)), std::istreambuf_iterator<char>()), "precious");
  EXPECT_EQ(fs::symlink_status(out / "report.json").type(), fs::file_type::regular);
  const mode_t old = ::umask(077);
  reports::write_file_atomic(out / "private.json", std::string("{}"));
  ::umask(old);
  EXPECT_EQ(fs::status(out / "private.json").permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
  reports::write_file_atomic(out / "public.json", std::string("{}"));
  EXPECT_EQ(fs::status(out / "public.json").permissions() & fs::perms::all,
            static_cast<fs::perms>(0666 & ~old));
}

TEST(HardOut, WorldWritableWithoutStickyIsRefused) {
  TempSuiteDir d;
  const fs::path shared = d.dir() / "shared";
  fs::create_directories(shared);
  ::chmod(shared.c_str(), 0777);
  EXPECT_NE(out_dir_problem(shared / "out").find("world-writable without the sticky bit"), std::string::npos);
  EXPECT_NE(out_dir_problem(shared).find("world-writable"), std::string::npos);
  ::chmod(shared.c_str(), 01777);
  EXPECT_EQ(out_dir_problem(shared / "out"), "");
  ::chmod(shared.c_str(), 0755);
  EXPECT_EQ(out_dir_problem(shared), "");
}

TEST(HardOut, CleanupRemovesOnlyWhatTheBenchRecorded) {
  TempSuiteDir d;
  const fs::path out = d.dir() / "out";
  const fs::path complete = out / "paper" / "scen" / "run-complete";
  const fs::path incomplete = out / "paper" / "scen" / "run-incomplete";
  const fs::path unlisted = out / "paper" / "scen" / "run-unlisted";
  const fs::path sibling = d.dir() / "sibling" / "important";
  for (const auto& p : {complete, incomplete, unlisted, sibling}) fs::create_directories(p);
  std::ofstream(complete / "run.json") << "{}";
  std::ofstream(complete / ".status.json.tmp.abc") << "partial";
  std::ofstream(incomplete / "plan.json") << "{}";
  std::ofstream(out / ".report.html.tmp.77.1") << "x";
  fs::create_directories(out / "evil");
  fs::create_directory_symlink(d.dir() / "sibling", out / "evil" / "link");
  record_run_dir(out, complete);
  record_run_dir(out, incomplete);
  std::ofstream(out / ".finhil-bench.runs", std::ios::app) << "../sibling/important\n/abs/path/x\nevil/link/important\n";
  const auto removed = clean_stale(out);
  EXPECT_TRUE(fs::exists(complete / "run.json"));
  EXPECT_FALSE(fs::exists(complete / ".status.json.tmp.abc"));
  EXPECT_FALSE(fs::exists(incomplete));
  EXPECT_TRUE(fs::exists(unlisted));  // not recorded by a bench: not touched
  EXPECT_TRUE(fs::exists(sibling));   // outside OUT, through '..' or a symlink: never touched
  EXPECT_FALSE(fs::exists(out / ".report.html.tmp.77.1"));
  EXPECT_EQ(removed.size(), 3u);
}

// A child process (sleep 30) with or without `env_entry` in its environment.
pid_t spawn_sleep(const char* env_entry) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    char* const argv[] = {const_cast<char*>("/bin/sleep"), const_cast<char*>("30"), nullptr};
    char* const envp[] = {const_cast<char*>(env_entry), nullptr};
    ::execve("/bin/sleep", argv, env_entry ? envp : argv + 2);
    ::_exit(127);
  }
  return pid;
}

bool alive(pid_t pid) {
  int st = 0;
  return ::waitpid(pid, &st, WNOHANG) == 0;
}

TEST(HardOut, ForgedNodesFileKillsNothing) {
  TempSuiteDir d;
  const std::string token = new_bench_token();
  const std::string entry = std::string(kBenchTokenEnv) + "=" + token;
  const pid_t victim = spawn_sleep(nullptr);  // an unrelated process of the same user
  const pid_t node = spawn_sleep(entry.c_str());  // a node a (killed) bench started
  ASSERT_GT(victim, 0);
  ASSERT_GT(node, 0);
  // wait until both have exec'd (their exe is /bin/sleep's)
  for (int i = 0; i < 2000; ++i) {
    std::error_code ec;
    const auto a = fs::read_symlink("/proc/" + std::to_string(victim) + "/exe", ec);
    const auto b = fs::read_symlink("/proc/" + std::to_string(node) + "/exe", ec);
    if (a.filename() == "sleep" && b.filename() == "sleep") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const std::string exe = fs::canonical("/bin/sleep").string();
  nlohmann::json nodes = nlohmann::json::array();
  for (pid_t p : {victim, node}) nodes.push_back({{"pid", p}, {"exe", exe}, {"start", process_start_time(p)}});
  const fs::path file = d.dir() / ".finhil-bench.nodes";
  std::ofstream(file) << nlohmann::json{{"bench_pid", 1}, {"token", token}, {"nodes", nodes}}.dump();
  std::ostringstream err;
  EXPECT_EQ(NodeRegistry::kill_leftovers(file, err), 1) << err.str();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  int st = 0;
  EXPECT_EQ(::waitpid(node, &st, 0), node);
  EXPECT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
  EXPECT_TRUE(alive(victim)) << "an unrelated process listed in a forged nodes file was killed";
  EXPECT_NE(err.str().find("not stopping pid " + std::to_string(victim)), std::string::npos) << err.str();
  ::kill(victim, SIGKILL);
  ::waitpid(victim, &st, 0);
}

// ---------------------------------------------------------------- options
TEST(HardOptions, BadNumbersAreRefusedBeforeOutExists) {
  TempSuiteDir d;
  const std::string suite = d.write("suite.yaml", kHead + "  - name: a\n");
  struct Case {
    const char* flag;
    void (*set)(BenchOptions&);
  };
  const Case cases[] = {
      {"--timeout", [](BenchOptions& o) { o.timeout_s = -1.0; }},
      {"--timeout", [](BenchOptions& o) { o.timeout_s = std::nan(""); }},
      {"--can-port", [](BenchOptions& o) { o.can_port = 70000; }},
      {"--startup-timeout", [](BenchOptions& o) { o.startup_timeout_s = 0.0; }},
  };
  for (const auto& c : cases) {
    BenchOptions o;
    o.suites = {suite};
    o.out = d.dir() / "out";
    o.progress = ProgressMode::kQuiet;
    c.set(o);
    std::ostringstream out, err;
    EXPECT_EQ(run_bench(o, out, err), 2) << c.flag;
    EXPECT_NE(err.str().find(c.flag), std::string::npos) << err.str();
    EXPECT_FALSE(fs::exists(o.out)) << c.flag;
  }
}

}  // namespace
}  // namespace finhil::bench::test
