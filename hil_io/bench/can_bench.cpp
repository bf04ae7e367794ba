// finhil_can_bench — one-way latency and frames/s through the udp backend between two PROCESSES on loopback,
// with and without bit-rate emulation. Prints one JSON document.
//
//   finhil_can_bench [--frames N] [--flood N] [--rate HZ] [--bitrate BPS] [--group G] [--port P]
//
// The parent is the sender; for every phase it starts a receiver child (this program with --role rx) on the
// same group, waits until it has joined, then sends. Each frame carries its CLOCK_MONOTONIC send time; the
// receiver takes the time in its receive callback (Boost.Asio event loop) — both processes share the clock, so
// the difference is the one-way latency: encode + sendto + kernel loopback + wakeup + decode (+ the emulated
// frame time when bitrate > 0). Phases: latency at a modest rate (no queueing), and a flood for frames/s.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "finhil/hil_io/bus.hpp"

extern char** environ;

using namespace finhil::hil_io;

namespace {

struct Args {
  std::string role = "tx";
  std::string uri;
  std::string group;
  int port = 0;
  long frames = 5000;    // latency phase
  long flood = 50000;    // throughput phase
  double rate = 2000.0;  // latency phase send rate [Hz]
  std::uint32_t bitrate = 1000000;
  long count = 0;        // rx: frames to expect
  double timeout = 20.0; // rx
};

std::string arg_value(int& i, int argc, char** argv) {
  if (i + 1 >= argc) {
    std::cerr << "finhil_can_bench: " << argv[i] << " needs a value\n";
    std::exit(2);
  }
  return argv[++i];
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--role") a.role = arg_value(i, argc, argv);
    else if (k == "--uri") a.uri = arg_value(i, argc, argv);
    else if (k == "--group") a.group = arg_value(i, argc, argv);
    else if (k == "--port") a.port = std::stoi(arg_value(i, argc, argv));
    else if (k == "--frames") a.frames = std::stol(arg_value(i, argc, argv));
    else if (k == "--flood") a.flood = std::stol(arg_value(i, argc, argv));
    else if (k == "--rate") a.rate = std::stod(arg_value(i, argc, argv));
    else if (k == "--bitrate") a.bitrate = static_cast<std::uint32_t>(std::stoul(arg_value(i, argc, argv)));
    else if (k == "--count") a.count = std::stol(arg_value(i, argc, argv));
    else if (k == "--timeout") a.timeout = std::stod(arg_value(i, argc, argv));
    else {
      std::cerr << "finhil_can_bench: unknown option '" << k << "'\n";
      std::exit(2);
    }
  }
  return a;
}

double pct(std::vector<double>& v, double p) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// ---- receiver child ----
int run_rx(const Args& a) {
  BusOptions o;
  o.rx_queue_capacity = 1 << 16;
  auto bus = make_bus(a.uri, o);
  std::vector<double> lat_us;
  lat_us.reserve(static_cast<std::size_t>(a.count));
  std::atomic<long> n{0};
  std::int64_t first_ns = 0, last_ns = 0;
  bus->set_receive_callback([&](const CanFrame& f) {
    const std::int64_t now = monotonic_now_ns();
    std::int64_t sent = 0;
    std::memcpy(&sent, f.data.data(), sizeof sent);
    if (lat_us.size() < lat_us.capacity()) lat_us.push_back(static_cast<double>(now - sent) * 1e-3);
    if (n.load() == 0) first_ns = now;
    last_ns = now;
    n.fetch_add(1);
  });
  bus->open();
  std::cout << "ready" << std::endl;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(a.timeout);
  long last = -1;
  auto last_change = std::chrono::steady_clock::now();
  while (n.load() < a.count && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (n.load() != last) {
      last = n.load();
      last_change = std::chrono::steady_clock::now();
    } else if (last > 0 && std::chrono::steady_clock::now() - last_change > std::chrono::milliseconds(500)) {
      break;  // sender finished, the rest was lost
    }
  }
  bus->close();
  const auto c = bus->counters();
  const long got = n.load();
  const double span_s = static_cast<double>(last_ns - first_ns) * 1e-9;
  std::vector<double> v = lat_us;
  std::ostringstream js;
  js << "{\"received\": " << got << ", \"expected\": " << a.count << ", \"kernel_dropped\": " << c.dropped
     << ", \"median_us\": " << pct(v, 0.5) << ", \"p99_us\": " << pct(v, 0.99) << ", \"max_us\": " << pct(v, 1.0)
     << ", \"frames_per_s\": " << (span_s > 0 ? static_cast<double>(got - 1) / span_s : 0.0) << "}";
  std::cout << js.str() << std::endl;
  return 0;
}

// ---- sender / orchestrator ----
struct Child {
  pid_t pid = -1;
  FILE* out = nullptr;
};

Child spawn_rx(const std::string& uri, long count) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawn_file_actions_addclose(&fa, fds[0]);
  const std::string count_s = std::to_string(count);
  std::vector<std::string> args = {"finhil_can_bench", "--role", "rx", "--uri", uri, "--count", count_s};
  std::vector<char*> argv;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  Child c;
  if (posix_spawn(&c.pid, "/proc/self/exe", &fa, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("posix_spawn failed");
  posix_spawn_file_actions_destroy(&fa);
  close(fds[1]);
  c.out = fdopen(fds[0], "r");
  char line[256];
  if (fgets(line, sizeof line, c.out) == nullptr || std::string(line).rfind("ready", 0) != 0)
    throw std::runtime_error("receiver did not start");
  return c;
}

std::string finish(Child& c) {
  char line[1024];
  std::string res = fgets(line, sizeof line, c.out) != nullptr ? std::string(line) : std::string("{}");
  while (!res.empty() && (res.back() == '\n')) res.pop_back();
  fclose(c.out);
  int st = 0;
  waitpid(c.pid, &st, 0);
  return res;
}

void send_all(Bus& bus, long n, double rate_hz) {
  CanFrame f;
  f.id = 0x181;
  f.dlc = 8;
  const auto period = rate_hz > 0 ? std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / rate_hz)) : std::chrono::nanoseconds(0);
  auto next = std::chrono::steady_clock::now();
  for (long i = 0; i < n; ++i) {
    if (rate_hz > 0) {
      next += period;
      std::this_thread::sleep_until(next);
    }
    for (;;) {
      const std::int64_t t = monotonic_now_ns();
      std::memcpy(f.data.data(), &t, sizeof t);
      const SendResult r = bus.send(f);
      if (r == SendResult::kOk) break;
      if (r != SendResult::kWouldBlock) throw std::runtime_error(std::string("send: ") + to_string(r));
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
  }
}

std::string phase(const std::string& base, const std::string& tx_query, long n, double rate) {
  Child c = spawn_rx(base, n);
  auto tx = open_bus(base + tx_query);
  send_all(*tx, n, rate);
  // an emulated sender transmits asynchronously: let it drain before closing
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (tx->counters().tx + tx->counters().tx_dropped < static_cast<std::uint64_t>(n) &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const std::string res = finish(c);
  tx->close();
  return res;
}

int run_tx(const Args& a) {
  const unsigned pid = static_cast<unsigned>(getpid());
  const std::string group = a.group.empty() ? "239.74.220." + std::to_string(1 + pid % 250) : a.group;
  const int port = a.port > 0 ? a.port : 46000 + static_cast<int>(pid % 2000);
  const std::string base = "udp://" + group + ":" + std::to_string(port);
  const std::string emu = "?bitrate=" + std::to_string(a.bitrate);
  std::ostringstream js;
  js << "{\n  \"bench\": \"finhil_can_bench\",\n  \"transport\": \"udp multicast on loopback, two processes\",\n"
     << "  \"uri\": \"" << base << "\",\n  \"frame\": \"0x181, 8 bytes\",\n"
     << "  \"latency_no_emulation\": {\"rate_hz\": " << a.rate << ", \"frames\": " << a.frames << ", \"result\": "
     << phase(base, "", a.frames, a.rate) << "},\n"
     << "  \"flood_no_emulation\": {\"frames\": " << a.flood << ", \"result\": " << phase(base, "", a.flood, 0) << "},\n"
     << "  \"latency_emulated\": {\"bitrate\": " << a.bitrate << ", \"rate_hz\": " << std::min(a.rate, 1000.0)
     << ", \"frames\": " << std::min(a.frames, 2000L) << ", \"result\": "
     << phase(base, emu, std::min(a.frames, 2000L), std::min(a.rate, 1000.0)) << "},\n"
     << "  \"flood_emulated\": {\"bitrate\": " << a.bitrate << ", \"frames\": " << std::min(a.flood, 20000L)
     << ", \"result\": " << phase(base, emu, std::min(a.flood, 20000L), 0) << "}\n}\n";
  std::cout << js.str();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Args a = parse(argc, argv);
    if (a.role == "rx") return run_rx(a);
    return run_tx(a);
  } catch (const std::exception& e) {
    std::cerr << "finhil_can_bench: " << e.what() << "\n";
    return 2;
  }
}
