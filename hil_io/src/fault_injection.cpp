// finhil::hil_io — deterministic fault injection decorator.
#include "finhil/hil_io/fault_injection.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/steady_timer.hpp>

namespace finhil::hil_io {

const char* to_string(CanFaultKind k) noexcept {
  switch (k) {
    case CanFaultKind::kDrop: return "drop";
    case CanFaultKind::kDelay: return "delay";
    case CanFaultKind::kCorrupt: return "corrupt";
    case CanFaultKind::kRepeat: return "repeat";
    case CanFaultKind::kStuck: return "stuck";
    case CanFaultKind::kBabble: return "babble";
    case CanFaultKind::kBusOff: return "bus_off";
  }
  return "?";
}

CanFaultKind parse_can_fault_kind(const std::string& s) {
  std::string t;
  for (char c : s) t.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  if (t.rfind("cf_", 0) == 0) t = t.substr(3);
  if (t == "drop") return CanFaultKind::kDrop;
  if (t == "delay") return CanFaultKind::kDelay;
  if (t == "corrupt") return CanFaultKind::kCorrupt;
  if (t == "repeat") return CanFaultKind::kRepeat;
  if (t == "stuck") return CanFaultKind::kStuck;
  if (t == "babble") return CanFaultKind::kBabble;
  if (t == "bus_off" || t == "busoff") return CanFaultKind::kBusOff;
  throw std::invalid_argument("unknown CAN fault kind '" + s +
                              "' (expected drop, delay, corrupt, repeat, stuck, babble, bus_off)");
}

// ---------------- FaultEngine ----------------
namespace {
std::uint64_t splitmix64(std::uint64_t& x) noexcept {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
constexpr std::size_t kStuckSlotsPerFault = 32;
}  // namespace

FaultEngine::FaultEngine(std::vector<CanFault> faults, std::uint64_t seed, FaultPath path, std::uint8_t node_id)
    : faults_(std::move(faults)), path_(path), node_(node_id) {
  std::uint64_t x = seed;
  for (auto& s : s_) s = splitmix64(x);
  stuck_.resize(faults_.size() * kStuckSlotsPerFault);
  for (const auto& f : faults_) {
    if (!(f.probability >= 0.0 && f.probability <= 1.0))
      throw std::invalid_argument("CAN fault '" + std::string(to_string(f.kind)) + "': probability " +
                                  std::to_string(f.probability) + " outside [0, 1]");
    if (f.delay_s < 0.0 || f.jitter_s < 0.0)
      throw std::invalid_argument("CAN fault '" + std::string(to_string(f.kind)) + "': negative delay_s/jitter_s");
    if (f.kind == CanFaultKind::kCorrupt && (f.corrupt_bits == 0 || f.corrupt_bits > 64))
      throw std::invalid_argument("CAN fault 'corrupt': corrupt_bits " + std::to_string(f.corrupt_bits) + " outside 1..64");
    if (f.kind == CanFaultKind::kRepeat && (f.repeat_count == 0 || f.repeat_count > kMaxOut - 1))
      throw std::invalid_argument("CAN fault 'repeat': repeat_count " + std::to_string(f.repeat_count) + " outside 1..15");
  }
}

std::uint64_t FaultEngine::next() noexcept {  // xoshiro256**
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}
double FaultEngine::uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

bool FaultEngine::active(const CanFault& f, double t_s) noexcept {
  return t_s >= f.t_start_s && (f.t_end_s < 0.0 || t_s < f.t_end_s);
}

bool FaultEngine::babble_active(std::size_t i, double t_s) const noexcept {
  return i < faults_.size() && faults_[i].kind == CanFaultKind::kBabble && active(faults_[i], t_s);
}

bool FaultEngine::matches(const CanFault& f, const CanFrame& fr) const noexcept {
  if (f.can_id != kAnyId && (f.can_id != fr.id)) return false;
  if (f.node_id == 0) return true;
  const unsigned node = path_ == FaultPath::kSend ? node_ : (fr.channel & 0xFFU);
  return node == f.node_id;
}

CanFrame FaultEngine::babble_frame(std::size_t i) const noexcept {
  const auto& f = faults_[i];
  CanFrame b{};
  b.id = f.can_id == kAnyId ? 0x000 : f.can_id;
  b.extended = b.id > 0x7FF;
  b.dlc = std::min<std::uint8_t>(f.babble_dlc, 8);
  for (std::size_t k = 0; k < b.dlc; ++k) b.data[k] = 0xA5;
  b.channel = node_;
  return b;
}

FaultCounters FaultEngine::counters() const noexcept {
  FaultCounters c;
  c.seen = seen_.load();
  c.dropped = dropped_.load();
  c.delayed = delayed_.load();
  c.corrupted = corrupted_.load();
  c.repeated = repeated_.load();
  c.stuck = stuck_n_.load();
  c.babbled = babbled_.load();
  c.bus_off = bus_off_.load();
  return c;
}

void FaultEngine::apply(const CanFrame& in, double t_s, Decision& d) noexcept {
  seen_.fetch_add(1, std::memory_order_relaxed);
  d.count = 1;
  d.bus_off = false;
  d.out[0] = Output{in, 0};
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const CanFault& f = faults_[i];
    if (f.kind == CanFaultKind::kBabble) continue;
    if (!active(f, t_s) || d.count == 0) continue;
    // every matching frame draws once per fault (keeps the random stream aligned with the frame sequence)
    if (!matches(f, d.out[0].frame)) continue;
    const double u = uniform();
    const bool hit = u < f.probability;
    switch (f.kind) {
      case CanFaultKind::kBusOff:
        d.count = 0;
        d.bus_off = true;
        bus_off_.fetch_add(1, std::memory_order_relaxed);
        break;
      case CanFaultKind::kDrop:
        if (hit) {
          d.count = 0;
          dropped_.fetch_add(1, std::memory_order_relaxed);
        }
        break;
      case CanFaultKind::kDelay:
        if (hit) {
          const double j = f.jitter_s > 0.0 ? (2.0 * uniform() - 1.0) * f.jitter_s : 0.0;
          const double delay = std::max(0.0, f.delay_s + j);
          for (std::size_t k = 0; k < d.count; ++k) d.out[k].delay_ns += static_cast<std::int64_t>(std::llround(delay * 1e9));
          delayed_.fetch_add(1, std::memory_order_relaxed);
        }
        break;
      case CanFaultKind::kCorrupt:
        if (hit) {
          CanFrame& fr = d.out[0].frame;
          const std::uint32_t nbits = static_cast<std::uint32_t>(fr.remote ? 0 : fr.dlc) * 8U;
          if (nbits == 0) break;
          const std::uint32_t flips = std::min(f.corrupt_bits, nbits);
          std::array<std::uint8_t, 64> mask{};
          for (std::uint32_t k = 0; k < flips;) {
            const auto bit = static_cast<std::uint32_t>(next() % nbits);
            const auto byte = bit / 8U;
            const auto m = static_cast<std::uint8_t>(1U << (bit % 8U));
            if ((mask[byte] & m) != 0) continue;
            mask[byte] = static_cast<std::uint8_t>(mask[byte] | m);
            ++k;
          }
          for (std::size_t k = 0; k < fr.dlc; ++k) fr.data[k] ^= mask[k];
          for (std::size_t k = 1; k < d.count; ++k) d.out[k].frame.data = fr.data;
          corrupted_.fetch_add(1, std::memory_order_relaxed);
        }
        break;
      case CanFaultKind::kRepeat:
        if (hit) {
          const Output first = d.out[0];
          for (std::uint32_t r = 0; r < f.repeat_count && d.count < kMaxOut; ++r) d.out[d.count++] = first;
          repeated_.fetch_add(1, std::memory_order_relaxed);
        }
        break;
      case CanFaultKind::kStuck: {
        CanFrame& fr = d.out[0].frame;
        StuckSlot* slot = nullptr;
        for (std::size_t k = 0; k < kStuckSlotsPerFault; ++k) {
          StuckSlot& s = stuck_[i * kStuckSlotsPerFault + k];
          if (s.used && s.id == fr.id && s.extended == fr.extended) {
            slot = &s;
            break;
          }
          if (!s.used) {  // first frame of this id in the window: freeze its payload
            s.used = true;
            s.id = fr.id;
            s.extended = fr.extended;
            s.dlc = fr.dlc;
            s.data = fr.data;
            slot = nullptr;
            break;
          }
        }
        if (slot != nullptr) {
          fr.dlc = slot->dlc;
          fr.data = slot->data;
          for (std::size_t k = 1; k < d.count; ++k) d.out[k].frame = fr;
          stuck_n_.fetch_add(1, std::memory_order_relaxed);
        }
        break;
      }
      case CanFaultKind::kBabble: break;
    }
  }
}

// ---------------- FaultInjector ----------------
struct FaultInjector::Impl {
  explicit Impl(boost::asio::io_context& io, std::size_t cap)
      : in(cap), efd_desc(io), timer(io), babble_timer(io) {
    heap.reserve(cap);
  }
  struct Delayed {
    CanFrame frame;
    std::int64_t due_ns = 0;
    std::uint64_t seq = 0;
  };
  MpmcQueue<Delayed> in;  // delayed frames from the sender / receive path to the event loop
  std::vector<Delayed> heap;
  int efd = -1;
  boost::asio::posix::stream_descriptor efd_desc;
  boost::asio::steady_timer timer;
  boost::asio::steady_timer babble_timer;
  std::uint64_t efd_buf = 0;
  std::uint64_t seq = 0;
  std::atomic<bool> open{false};
  std::atomic<std::uint64_t> delay_overflow{0};
};

namespace {
struct DueLater {
  template <typename D>
  bool operator()(const D& a, const D& b) const noexcept {
    return a.due_ns != b.due_ns ? a.due_ns > b.due_ns : a.seq > b.seq;
  }
};
}  // namespace

namespace {
// The injector's timers run on the inner bus's event loop, so every callback comes from one thread.
BusOptions injector_options(BusOptions o, Bus* inner) {
  if (o.io == nullptr && inner != nullptr) o.io = &inner->io();
  return o;
}
}  // namespace

FaultInjector::FaultInjector(std::unique_ptr<Bus> inner, FaultInjectorConfig config, BusOptions options)
    : Bus(inner ? inner->uri() : std::string("fault:"), injector_options(options, inner.get())),
      inner_(std::move(inner)),
      cfg_(std::move(config)),
      engine_(cfg_.faults, cfg_.seed, cfg_.path, cfg_.node_id) {
  if (!inner_) throw std::invalid_argument("FaultInjector: no inner bus");
  impl_ = std::make_unique<Impl>(io(), cfg_.delay_capacity);
  set_bitrate(inner_->bitrate());
  inner_->set_receive_callback([this](const CanFrame& f) { on_inner_frame(f); });
}

FaultInjector::~FaultInjector() { close(); }

bool FaultInjector::is_open() const noexcept { return impl_->open.load() && inner_->is_open(); }

void FaultInjector::set_filters(std::vector<IdFilter> filters) {
  Bus::set_filters(filters);
  inner_->set_filters(std::move(filters));
}

void FaultInjector::open() {
  if (impl_->open.load()) return;
  auto& m = *impl_;
  m.efd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (m.efd < 0) throw std::runtime_error("fault injector on '" + uri() + "': eventfd() failed");
  m.efd_desc.assign(m.efd);
  origin_ns_.store(monotonic_now_ns());
  m.open.store(true);
  // delayed-frame service: drain the queue into a heap, release due frames, re-arm the timer
  struct Service {
    FaultInjector* self;
    void run() const {
      auto& im = *self->impl_;
      Impl::Delayed d;
      while (im.in.try_pop(d)) {
        im.heap.push_back(d);
        std::push_heap(im.heap.begin(), im.heap.end(), DueLater{});
      }
      const std::int64_t now = monotonic_now_ns();
      while (!im.heap.empty() && im.heap.front().due_ns <= now) {
        std::pop_heap(im.heap.begin(), im.heap.end(), DueLater{});
        const CanFrame f = im.heap.back().frame;
        im.heap.pop_back();
        self->forward(f);
      }
      if (!im.heap.empty()) {
        im.timer.expires_at(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(im.heap.front().due_ns)));
        im.timer.async_wait([s = *this](const boost::system::error_code& ec) {
          if (!ec && s.self->impl_->open.load()) s.run();
        });
      }
    }
  };
  struct Wake {
    FaultInjector* self;
    void operator()(const boost::system::error_code& ec) const {
      auto& im = *self->impl_;
      if (ec || !im.open.load()) return;
      [[maybe_unused]] const auto r = ::read(im.efd, &im.efd_buf, sizeof im.efd_buf);
      Service{self}.run();
      im.efd_desc.async_wait(boost::asio::posix::stream_descriptor::wait_read, *this);
    }
  };
  m.efd_desc.async_wait(boost::asio::posix::stream_descriptor::wait_read, Wake{this});
  // babbling node(s): a periodic flood while the fault window is active
  bool any_babble = false;
  for (const auto& f : cfg_.faults) any_babble = any_babble || f.kind == CanFaultKind::kBabble;
  if (any_babble) {
    struct Babble {
      FaultInjector* self;
      void operator()(const boost::system::error_code& ec) const {
        auto& im = *self->impl_;
        if (ec || !im.open.load()) return;
        const double t = static_cast<double>(monotonic_now_ns() - self->origin_ns_.load()) * 1e-9;
        double period = 1.0;
        const auto& faults = self->engine_.faults();
        for (std::size_t i = 0; i < faults.size(); ++i) {
          if (faults[i].kind != CanFaultKind::kBabble) continue;
          const double p = faults[i].delay_s > 0.0 ? faults[i].delay_s : 100e-6;
          period = std::min(period, p);
          if (!self->engine_.babble_active(i, t)) continue;
          self->engine_.count_babbled();
          self->forward(self->engine_.babble_frame(i));
        }
        im.babble_timer.expires_at(im.babble_timer.expiry() +
                                   std::chrono::nanoseconds(static_cast<std::int64_t>(period * 1e9)));
        im.babble_timer.async_wait(*this);
      }
    };
    m.babble_timer.expires_after(std::chrono::nanoseconds(0));
    m.babble_timer.async_wait(Babble{this});
  }
  start_loop();
  if (!inner_->is_open()) inner_->open();
}

void FaultInjector::close() noexcept {
  auto& m = *impl_;
  inner_->close();
  if (!m.open.exchange(false)) return;
  stop_loop();
  boost::system::error_code ec;
  m.timer.cancel();
  m.babble_timer.cancel();
  m.efd_desc.cancel(ec);
  m.efd_desc.close(ec);
  m.efd = -1;
  m.heap.clear();
}

void FaultInjector::forward(const CanFrame& f) noexcept {
  if (cfg_.path == FaultPath::kSend) {
    if (inner_->send(f) == SendResult::kOk) count_tx();
    else count_tx_dropped();
  } else {
    deliver(f);
  }
}

SendResult FaultInjector::send(const CanFrame& frame) noexcept {
  if (!is_open()) return SendResult::kNotOpen;
  if (cfg_.path == FaultPath::kReceive) {
    const SendResult r = inner_->send(frame);
    if (r == SendResult::kOk) count_tx();
    return r;
  }
  const double t = static_cast<double>(monotonic_now_ns() - origin_ns_.load()) * 1e-9;
  FaultEngine::Decision d;
  engine_.apply(frame, t, d);
  if (d.bus_off) {
    count_tx_dropped();
    return SendResult::kBusOff;
  }
  SendResult first = SendResult::kOk;
  for (std::size_t k = 0; k < d.count; ++k) {
    if (d.out[k].delay_ns > 0) {
      auto& m = *impl_;
      if (!m.in.try_push(Impl::Delayed{d.out[k].frame, monotonic_now_ns() + d.out[k].delay_ns, m.seq++})) {
        m.delay_overflow.fetch_add(1);
        count_tx_dropped();
        if (k == 0) first = SendResult::kWouldBlock;
        continue;
      }
      const std::uint64_t one = 1;
      [[maybe_unused]] const auto w = ::write(m.efd, &one, sizeof one);
    } else {
      const SendResult r = inner_->send(d.out[k].frame);
      if (r == SendResult::kOk) count_tx();
      else count_tx_dropped();
      if (k == 0) first = r;
    }
  }
  return first;  // a dropped frame reports kOk: the sender cannot know (like a real bus without ACK check)
}

void FaultInjector::on_inner_frame(const CanFrame& f) noexcept {
  if (cfg_.path == FaultPath::kSend) {
    deliver(f);
    return;
  }
  const double t = static_cast<double>(monotonic_now_ns() - origin_ns_.load()) * 1e-9;
  FaultEngine::Decision d;
  engine_.apply(f, t, d);
  auto& m = *impl_;
  for (std::size_t k = 0; k < d.count; ++k) {
    if (d.out[k].delay_ns > 0) {
      if (!m.in.try_push(Impl::Delayed{d.out[k].frame, monotonic_now_ns() + d.out[k].delay_ns, m.seq++})) {
        count_dropped();
        continue;
      }
      const std::uint64_t one = 1;
      [[maybe_unused]] const auto w = ::write(m.efd, &one, sizeof one);
    } else {
      deliver(d.out[k].frame);
    }
  }
}

std::unique_ptr<Bus> with_faults(std::unique_ptr<Bus> bus, FaultInjectorConfig config) {
  if (config.faults.empty()) return bus;
  const bool was_open = bus->is_open();
  auto fi = std::make_unique<FaultInjector>(std::move(bus), std::move(config));
  if (was_open) fi->open();
  return fi;
}

}  // namespace finhil::hil_io
