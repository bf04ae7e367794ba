// finhil can — CAN bus tools on any finhil bus URI (socketcan:, udp://, inproc://):
//   finhil can dump URI [--dbc FILE] [--count N] [--duration S] [--filter ID:MASK]...  decoded live view
//   finhil can log URI FILE [--count N] [--duration S] [--iface NAME]                  candump -l format
//   finhil can send URI ID#DATA... [--repeat N] [--interval S]                         cansend syntax
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "subcommand.hpp"

namespace {

using finhil::hil_io::CanFrame;

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

// ---- a small DBC reader (BO_ / SG_ lines; Intel and Motorola byte order; signed; scale/offset; unit) ----
struct DbcSignal {
  std::string name;
  unsigned start = 0, length = 0;
  bool intel = true, is_signed = false;
  double scale = 1.0, offset = 0.0;
  std::string unit;
};
struct DbcMessage {
  std::string name;
  unsigned dlc = 8;
  std::vector<DbcSignal> signals;
};
using Dbc = std::map<std::uint32_t, DbcMessage>;  // key: id | 0x80000000 for extended (DBC convention)

Dbc read_dbc(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("--dbc '" + path + "': cannot open");
  Dbc dbc;
  DbcMessage* cur = nullptr;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "BO_") {
      std::uint64_t id = 0;
      std::string name;
      unsigned dlc = 0;
      s >> id >> name >> dlc;
      if (!s || name.empty() || name.back() != ':')
        throw std::runtime_error("--dbc '" + path + "' line " + std::to_string(lineno) + ": bad BO_ line '" + line + "'");
      name.pop_back();
      cur = &dbc[static_cast<std::uint32_t>(id)];
      cur->name = name;
      cur->dlc = dlc;
    } else if (tag == "SG_" && cur != nullptr) {
      // SG_ name [mux] : start|len@order sign (scale,offset) [min|max] "unit" receivers
      const auto colon = line.find(':');
      if (colon == std::string::npos) continue;
      std::istringstream head(line.substr(0, colon));
      std::string sg, name;
      head >> sg >> name;
      DbcSignal sig;
      sig.name = name;
      const std::string rest = line.substr(colon + 1);
      char order = '1', sign = '+';
      double mn = 0, mx = 0;
      char unit[64] = {0};
      if (std::sscanf(rest.c_str(), " %u|%u@%c%c (%lf,%lf) [%lf|%lf] \"%63[^\"]\"", &sig.start, &sig.length, &order, &sign,
                      &sig.scale, &sig.offset, &mn, &mx, unit) < 8)
        throw std::runtime_error("--dbc '" + path + "' line " + std::to_string(lineno) + ": bad SG_ line '" + line + "'");
      sig.intel = order == '1';
      sig.is_signed = sign == '-';
      sig.unit = unit;
      if (sig.length == 0 || sig.length > 64) throw std::runtime_error("--dbc '" + path + "': signal " + name + " length");
      cur->signals.push_back(sig);
    }
  }
  if (dbc.empty()) throw std::runtime_error("--dbc '" + path + "': no BO_ messages found");
  return dbc;
}

bool bit_at(const CanFrame& f, unsigned bit) { return (bit / 8 < f.dlc) && ((f.data[bit / 8] >> (bit % 8)) & 1U); }

double decode_signal(const CanFrame& f, const DbcSignal& s, bool& ok) {
  std::uint64_t raw = 0;
  ok = true;
  if (s.intel) {
    if (s.start + s.length > 8U * f.dlc) ok = false;
    for (unsigned i = 0; i < s.length; ++i) raw |= static_cast<std::uint64_t>(bit_at(f, s.start + i)) << i;
  } else {
    unsigned b = s.start;
    for (unsigned i = 0; i < s.length; ++i) {
      if (b / 8 >= f.dlc) ok = false;
      raw = (raw << 1U) | static_cast<std::uint64_t>(bit_at(f, b));
      b = (b % 8 == 0) ? b + 15 : b - 1;
    }
  }
  double v = 0;
  if (s.is_signed && s.length < 64 && ((raw >> (s.length - 1)) & 1U)) {
    v = static_cast<double>(static_cast<std::int64_t>(raw) - (static_cast<std::int64_t>(1) << s.length));
  } else if (s.is_signed && s.length == 64) {
    v = static_cast<double>(static_cast<std::int64_t>(raw));
  } else {
    v = static_cast<double>(raw);
  }
  return v * s.scale + s.offset;
}

std::string describe(const CanFrame& f, const Dbc* dbc) {
  char ts[40];
  std::snprintf(ts, sizeof ts, "(%lld.%06lld)", static_cast<long long>(f.timestamp_ns / 1000000000LL),
                static_cast<long long>((f.timestamp_ns % 1000000000LL) / 1000));
  std::ostringstream o;
  o.precision(10);
  o << ts << "  ";
  char id[16];
  if (f.extended) std::snprintf(id, sizeof id, "%08X", f.id);
  else std::snprintf(id, sizeof id, "     %03X", f.id);
  o << id << "   [" << static_cast<int>(f.dlc) << "] ";
  if (f.remote) {
    o << " remote request";
  } else {
    for (std::size_t i = 0; i < f.dlc; ++i) {
      char b[4];
      std::snprintf(b, sizeof b, " %02X", f.data[i]);
      o << b;
    }
  }
  if (f.error) o << "   ERRORFRAME";
  if (dbc != nullptr) {
    const auto it = dbc->find(f.extended ? (f.id | 0x80000000U) : f.id);
    if (it != dbc->end()) {
      o << "   " << it->second.name << ":";
      if (f.dlc != it->second.dlc) o << " (DLC " << static_cast<int>(f.dlc) << " != " << it->second.dlc << ")";
      for (const auto& s : it->second.signals) {
        bool ok = true;
        const double v = decode_signal(f, s, ok);
        if (!ok) continue;
        o << " " << s.name << "=" << v << (s.unit.empty() ? "" : " ") << s.unit;
      }
    } else {
      o << "   (not in DBC)";
    }
  }
  return o.str();
}

struct Bounds {
  std::int64_t count = -1;   // < 0: unbounded
  double duration = -1.0;    // < 0: unbounded
};

// Receives until count/duration/SIGINT; calls fn for each frame. Returns frames received.
template <typename Fn>
std::int64_t receive_loop(finhil::hil_io::Bus& bus, const Bounds& b, Fn fn) {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const auto t0 = std::chrono::steady_clock::now();
  std::int64_t n = 0;
  std::vector<CanFrame> buf(256);
  while (!g_stop.load()) {
    if (b.count >= 0 && n >= b.count) break;
    if (b.duration >= 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= b.duration)
      break;
    const std::size_t k = bus.poll(buf.data(), buf.size());
    for (std::size_t i = 0; i < k; ++i) {
      if (b.count >= 0 && n >= b.count) break;
      fn(buf[i]);
      ++n;
    }
    if (k == 0) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  return n;
}

struct Opts {
  std::string uri, file, dbc, iface = "can0";
  std::vector<std::string> frames, filters;
  std::int64_t count = -1;
  double duration = -1.0, interval = 0.0;
  int repeat = 1;
  bool quiet = false;
};

std::vector<finhil::hil_io::IdFilter> parse_filters(const std::vector<std::string>& in) {
  std::vector<finhil::hil_io::IdFilter> out;
  for (const auto& s : in) {
    const auto c = s.find(':');
    try {
      if (c == std::string::npos) throw std::invalid_argument("no ':'");
      finhil::hil_io::IdFilter f;
      f.id = static_cast<std::uint32_t>(std::stoul(s.substr(0, c), nullptr, 16));
      std::string m = s.substr(c + 1);
      if (!m.empty() && m.front() == '~') {
        f.invert = true;
        m = m.substr(1);
      }
      f.mask = static_cast<std::uint32_t>(std::stoul(m, nullptr, 16));
      out.push_back(f);
    } catch (const std::exception&) {
      throw std::invalid_argument("--filter '" + s + "': expected hex ID:MASK (candump syntax, e.g. 180:780)");
    }
  }
  return out;
}

int run_dump(const Opts& o) {
  std::unique_ptr<Dbc> dbc;
  if (!o.dbc.empty()) dbc = std::make_unique<Dbc>(read_dbc(o.dbc));
  auto bus = finhil::hil_io::make_bus(o.uri);
  bus->set_filters(parse_filters(o.filters));
  bus->open();
  std::cerr << "finhil can dump: listening on " << o.uri << std::endl;
  // The rate over the traffic seen (first to last frame), not the load meter's last window: that window is empty
  // once the traffic has stopped, and reported "0 frames/s" at the end of every run.
  std::int64_t t_first = 0, t_last = 0;
  std::uint64_t n = 0;
  receive_loop(*bus, Bounds{o.count, o.duration}, [&](const CanFrame& f) {
    const std::int64_t t = finhil::hil_io::monotonic_now_ns();
    if (n++ == 0) t_first = t;
    t_last = t;
    std::cout << describe(f, dbc.get()) << "\n" << std::flush;
  });
  const auto c = bus->counters();
  const double span_s = static_cast<double>(t_last - t_first) * 1e-9;
  std::cerr << "finhil can dump: rx " << c.rx << ", dropped " << c.dropped << ", errors " << c.errors << "; " << n
            << " frames";
  if (n > 1 && span_s > 0.0)
    std::cerr << " in " << span_s << " s, " << static_cast<double>(n - 1) / span_s << " frames/s while traffic flowed";
  std::cerr << "\n";
  return 0;
}

int run_log(const Opts& o) {
  auto bus = finhil::hil_io::make_bus(o.uri);
  bus->set_filters(parse_filters(o.filters));
  finhil::hil_io::CandumpLogWriter w(o.file, o.iface);
  bus->open();
  if (!o.quiet) std::cerr << "finhil can log: listening on " << o.uri << std::endl;
  const auto n = receive_loop(*bus, Bounds{o.count, o.duration}, [&](const CanFrame& f) {
    if (!w.write(f)) throw std::runtime_error("log '" + o.file + "': write failed");
  });
  w.flush();
  const auto c = bus->counters();
  if (!o.quiet)
    std::cerr << "finhil can log: " << n << " frames to " << o.file << " (dropped " << c.dropped << ", errors " << c.errors << ")\n";
  return 0;
}

int run_send(const Opts& o) {
  std::vector<CanFrame> frames;
  for (const auto& s : o.frames) {
    auto f = finhil::hil_io::parse_can_frame(s);
    if (!f) throw std::invalid_argument("frame '" + s + "': expected ID#DATA (e.g. 181#DEADBEEF, 1ABCDEF0#00, 123#R, 123##1AABB)");
    frames.push_back(*f);
  }
  auto bus = finhil::hil_io::open_bus(o.uri);
  std::uint64_t sent = 0;
  for (int r = 0; r < o.repeat; ++r) {
    for (const auto& f : frames) {
      finhil::hil_io::SendResult res = finhil::hil_io::SendResult::kWouldBlock;
      for (int attempt = 0; attempt < 1000 && res == finhil::hil_io::SendResult::kWouldBlock; ++attempt) {
        res = bus->send(f);
        if (res == finhil::hil_io::SendResult::kWouldBlock) std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      if (res != finhil::hil_io::SendResult::kOk) {
        std::cerr << "finhil can send: " << to_string(res) << "\n";
        return 2;
      }
      ++sent;
      if (o.interval > 0) std::this_thread::sleep_for(std::chrono::duration<double>(o.interval));
    }
  }
  // an emulated bus transmits asynchronously: wait until every frame left (bounded)
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (bus->counters().tx < sent && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return bus->counters().tx >= sent ? 0 : 2;
}

const finhil::cli::Registrar reg{"can", "CAN bus tools: dump (decoded view), log (candump format), send", [](CLI::App& app) {
  auto o = std::make_shared<Opts>();
  app.require_subcommand(1);
  auto* dump = app.add_subcommand("dump", "live view of a bus like candump; --dbc decodes signals");
  dump->add_option("uri", o->uri, "bus URI (socketcan:can0, udp://239.74.163.2:43113, inproc://name)")->required();
  dump->add_option("--dbc", o->dbc, "DBC file to decode signals with")->check(CLI::ExistingFile);
  dump->add_option("--count", o->count, "stop after N frames");
  dump->add_option("--duration", o->duration, "stop after S seconds");
  dump->add_option("--filter", o->filters, "hex ID:MASK acceptance filter (ID:~MASK inverts), repeatable");
  auto* log = app.add_subcommand("log", "record a bus to a candump log file (canplayer / python-can readable)");
  log->add_option("uri", o->uri, "bus URI")->required();
  log->add_option("file", o->file, "log file to write")->required();
  log->add_option("--count", o->count, "stop after N frames");
  log->add_option("--duration", o->duration, "stop after S seconds");
  log->add_option("--iface", o->iface, "interface name written into the log (default can0)");
  log->add_option("--filter", o->filters, "hex ID:MASK acceptance filter, repeatable");
  log->add_flag("--quiet", o->quiet, "no summary on stderr");
  auto* send = app.add_subcommand("send", "send frames (cansend syntax ID#DATA)");
  send->add_option("uri", o->uri, "bus URI")->required();
  send->add_option("frames", o->frames, "ID#DATA frames")->required();
  send->add_option("--repeat", o->repeat, "send the list N times")->check(CLI::PositiveNumber);
  send->add_option("--interval", o->interval, "seconds between frames");
  return [o, dump, log, send]() -> int {
    try {
      if (dump->parsed()) return run_dump(*o);
      if (log->parsed()) return run_log(*o);
      if (send->parsed()) return run_send(*o);
    } catch (const std::exception& e) {
      std::cerr << "finhil can: " << e.what() << "\n";
      return 2;
    }
    return 2;
  };
}};

}  // namespace
