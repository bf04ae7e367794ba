// finhil_dds_tool — two-process DDS test helper (run by dds_process_test.sh).
//   pub   [--run-id ID] [--batches N] [--readers N] [--linger-ms MS] [--wait-file PATH]
//         (--wait-file: also wait until PATH exists before writing the batches — the remote reader's
//         "I have matched" signal)
//         writes the test Plan at once (transient-local), then waits for N telemetry readers and writes N
//         TelemetryBatch samples, waits for acknowledgments, lingers, exits 0.
//   sub   [--run-id ID] [--batches N] [--timeout-ms MS] [--ready-file PATH]
//         (--ready-file: created once the telemetry reader has matched a writer, for pub --wait-file)
//         waits for the Plan and N batches and checks every value against samples.hpp; exit 0 ok, 1 wrong/missing.
//   status-pub [--period-ms MS]     publishes NodeStatus forever (the test kill -9s it).
//   status-unregister [--wait-file PATH] [--readers N] [--linger-ms MS]
//         5 NodeStatus samples of node "status-pub", then unregister() (a clean node exit), exit 0.
//   watch-liveliness [--timeout-ms MS] [--recover 1]
//         prints ALIVE once a status writer is alive, then NOT_ALIVE <CLOCK_REALTIME ns> when its liveliness
//         is lost; exit 0 then, 1 on timeout. --recover 1: then also wait for it to become alive again
//         (SIGSTOP/SIGCONT) and print ALIVE_AGAIN <ns>.
// Domain, profile and partition: FINHIL_DDS_DOMAIN / FINHIL_DDS_PROFILE / FINHIL_DDS_PARTITION.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <filesystem>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include <finhil/dds/dds.hpp>

#include "samples.hpp"

namespace fd = finhil::dds;
using namespace std::chrono_literals;

namespace {
struct Args {
  std::string mode;
  std::string run_id = "run-test";
  std::uint32_t batches = 3;
  int readers = 1;
  long linger_ms = 0;
  long timeout_ms = 15000;
  long period_ms = 100;
  std::string wait_file;
  std::string ready_file;
  bool recover = false;
};

long to_long(const char* s) { return std::strtol(s, nullptr, 10); }

Args parse(int argc, char** argv) {
  Args a;
  if (argc < 2) throw std::runtime_error("usage: finhil_dds_tool pub|sub|status-pub|watch-liveliness [options]");
  a.mode = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) throw std::runtime_error("missing value after " + k);
    const char* v = argv[++i];
    if (k == "--run-id") a.run_id = v;
    else if (k == "--batches") a.batches = static_cast<std::uint32_t>(to_long(v));
    else if (k == "--readers") a.readers = static_cast<int>(to_long(v));
    else if (k == "--linger-ms") a.linger_ms = to_long(v);
    else if (k == "--timeout-ms") a.timeout_ms = to_long(v);
    else if (k == "--period-ms") a.period_ms = to_long(v);
    else if (k == "--wait-file") a.wait_file = v;
    else if (k == "--ready-file") a.ready_file = v;
    else if (k == "--recover") a.recover = to_long(v) != 0;
    else throw std::runtime_error("unknown option " + k);
  }
  return a;
}

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

int run_pub(const Args& a) {
  fd::Participant participant("dds_tool_pub");
  fd::PlanWriter plan_writer(participant);
  fd::TelemetryWriter tel_writer(participant);
  if (!plan_writer.write(fd::test::make_plan(a.run_id))) {
    std::fprintf(stderr, "pub: plan write failed\n");
    return 1;
  }
  std::printf("PUB plan written\n");
  std::fflush(stdout);
  if (a.batches > 0) {
    if (!tel_writer.wait_for_matched(a.readers, std::chrono::milliseconds(a.timeout_ms))) {
      std::fprintf(stderr, "pub: no telemetry reader matched within %ld ms\n", a.timeout_ms);
      return 1;
    }
    if (!a.wait_file.empty()) {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(a.timeout_ms);
      while (!std::filesystem::exists(a.wait_file)) {
        if (std::chrono::steady_clock::now() > deadline) {
          std::fprintf(stderr, "pub: %s did not appear within %ld ms\n", a.wait_file.c_str(), a.timeout_ms);
          return 1;
        }
        std::this_thread::sleep_for(5ms);
      }
    }
    for (std::uint32_t b = 0; b < a.batches; ++b) {
      if (!tel_writer.write(fd::test::make_telemetry(a.run_id, b))) {
        std::fprintf(stderr, "pub: telemetry write %u failed\n", b);
        return 1;
      }
    }
    std::printf("PUB %u telemetry batches written\n", a.batches);
    std::fflush(stdout);
  }
  if (!tel_writer.wait_for_acknowledgments(std::chrono::milliseconds(a.timeout_ms)) ||
      !plan_writer.wait_for_acknowledgments(std::chrono::milliseconds(a.timeout_ms))) {
    std::fprintf(stderr, "pub: samples not acknowledged\n");
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(a.linger_ms));
  return 0;
}

int run_sub(const Args& a) {
  std::mutex m;
  std::condition_variable cv;
  bool plan_ok = false;
  std::set<std::uint32_t> batches_ok;
  std::string error;
  fd::Participant participant("dds_tool_sub");
  const auto expected_plan = fd::test::make_plan(a.run_id);
  fd::ReaderHooks<finhil::msg::Plan> ph;
  ph.on_data = [&](const finhil::msg::Plan& p, const fd::SampleMeta&) {
    std::lock_guard<std::mutex> lock(m);
    if (p == expected_plan) plan_ok = true;
    else error = "plan differs from the expected one (run_id " + p.run_id() + ")";
    cv.notify_all();
  };
  fd::ReaderHooks<finhil::msg::TelemetryBatch> th;
  th.on_data = [&](const finhil::msg::TelemetryBatch& b, const fd::SampleMeta&) {
    std::lock_guard<std::mutex> lock(m);
    if (b == fd::test::make_telemetry(a.run_id, b.batch_index())) batches_ok.insert(b.batch_index());
    else error = "telemetry batch " + std::to_string(b.batch_index()) + " differs from the expected one";
    cv.notify_all();
  };
  fd::PlanReader plan_reader(participant, std::move(ph));
  fd::TelemetryReader tel_reader(participant, std::move(th));
  if (!a.ready_file.empty()) {
    if (!tel_reader.wait_for_matched(1, std::chrono::milliseconds(a.timeout_ms))) {
      std::fprintf(stderr, "sub: FAIL no telemetry writer matched\n");
      return 1;
    }
    std::FILE* f = std::fopen(a.ready_file.c_str(), "w");
    if (f != nullptr) std::fclose(f);
  }
  std::unique_lock<std::mutex> lock(m);
  const bool done = cv.wait_for(lock, std::chrono::milliseconds(a.timeout_ms), [&] {
    return !error.empty() || (plan_ok && batches_ok.size() >= a.batches);
  });
  if (!error.empty()) {
    std::fprintf(stderr, "sub: FAIL %s\n", error.c_str());
    return 1;
  }
  if (!done) {
    std::fprintf(stderr, "sub: FAIL timeout: plan %s, %zu/%u telemetry batches\n", plan_ok ? "ok" : "missing",
                 batches_ok.size(), a.batches);
    return 1;
  }
  std::printf("SUB ok: plan (%zu-char plant card) and %u telemetry batches match\n",
              expected_plan.plant_card_yaml().size(), a.batches);
  return 0;
}

int run_status_pub(const Args& a) {
  fd::Participant participant("dds_tool_status");
  fd::StatusWriter writer(participant);
  finhil::msg::NodeStatus s;
  s.node_name("status-pub");
  s.role(finhil::msg::ROLE_CONTROLLER);
  s.state(finhil::msg::NS_RUNNING);
  for (std::uint64_t k = 0;; ++k) {
    s.cycles(k);
    writer.write(s);
    if (k == 0) {
      std::printf("STATUS-PUB ready\n");
      std::fflush(stdout);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(a.period_ms));
  }
}

// A node's clean exit as NodeHost does it: status samples, then unregister() of its instance. The reader (a
// second vendor's) must see the instance go away: with the bounded node_name key the unregister's key hash is the
// key itself. --wait-file: start once the reader exists (its ready file).
int run_status_unregister(const Args& a) {
  fd::Participant participant("dds_tool_status");
  fd::StatusWriter writer(participant);
  if (!a.wait_file.empty()) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(a.timeout_ms);
    while (!std::filesystem::exists(a.wait_file) && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(10ms);
  }
  if (!writer.wait_for_matched(a.readers, std::chrono::milliseconds(a.timeout_ms))) {
    std::fprintf(stderr, "status-unregister: FAIL no reader matched\n");
    return 1;
  }
  finhil::msg::NodeStatus s;
  s.node_name("status-pub");
  s.role(finhil::msg::ROLE_PLANT);
  s.state(finhil::msg::NS_IDLE);
  for (std::uint64_t k = 0; k < 5; ++k) {
    s.cycles(k);
    writer.write(s);
    std::this_thread::sleep_for(std::chrono::milliseconds(a.period_ms));
  }
  const bool ok = writer.unregister(s);
  writer.wait_for_acknowledgments(std::chrono::milliseconds(2000));
  std::printf("STATUS-UNREGISTER %s\n", ok ? "sent" : "refused");
  std::fflush(stdout);
  std::this_thread::sleep_for(std::chrono::milliseconds(a.linger_ms));
  return ok ? 0 : 1;
}

int run_watch(const Args& a) {
  std::atomic<bool> seen_alive{false};
  std::atomic<std::int64_t> lost_ns{0};
  std::atomic<std::int64_t> back_ns{0};
  fd::Participant participant("dds_tool_watch");
  fd::ReaderHooks<finhil::msg::NodeStatus> h;
  h.on_liveliness_changed = [&](const fd::LivelinessStatus& s) {
    if (s.alive_count > 0 && !seen_alive.exchange(true)) {
      std::printf("ALIVE\n");
      std::fflush(stdout);
    }
    if (seen_alive && s.not_alive_count_change > 0 && lost_ns == 0) {
      lost_ns = realtime_ns();
      std::printf("NOT_ALIVE %lld\n", static_cast<long long>(lost_ns.load()));
      std::fflush(stdout);
    }
    if (lost_ns != 0 && s.alive_count_change > 0 && back_ns == 0) back_ns = realtime_ns();
  };
  h.on_data = [](const finhil::msg::NodeStatus&, const fd::SampleMeta&) {};
  fd::StatusReader reader(participant, std::move(h));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(a.timeout_ms);
  while ((lost_ns == 0 || (a.recover && back_ns == 0)) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(5ms);
  }
  if (lost_ns == 0) {
    std::fprintf(stderr, "watch: FAIL no liveliness loss reported within %ld ms (alive seen: %d)\n",
                 a.timeout_ms, seen_alive ? 1 : 0);
    return 1;
  }
  if (a.recover) {
    if (back_ns == 0) {
      std::fprintf(stderr, "watch: FAIL the writer never became alive again\n");
      return 1;
    }
    std::printf("ALIVE_AGAIN %lld\n", static_cast<long long>(back_ns.load()));
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    const Args a = parse(argc, argv);
    if (a.mode == "pub") return run_pub(a);
    if (a.mode == "sub") return run_sub(a);
    if (a.mode == "status-pub") return run_status_pub(a);
    if (a.mode == "watch-liveliness") return run_watch(a);
    if (a.mode == "status-unregister") return run_status_unregister(a);
    std::fprintf(stderr, "unknown mode %s\n", a.mode.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "finhil_dds_tool: %s\n", e.what());
    return 2;
  }
}
