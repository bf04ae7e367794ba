// finhil::hil_io — in-memory CAN bus (process-wide registry of named hubs).
#include "finhil/hil_io/inproc_bus.hpp"

#include <sys/eventfd.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>

#include "emulated_transmitter.hpp"

namespace finhil::hil_io {

class InprocHub {
 public:
  static constexpr std::size_t kMaxMembers = 64;
  explicit InprocHub(std::string name) : name_(std::move(name)) {}
  ~InprocHub() {
    if (emu_) {
      // the transmitter's handlers run on io_; stop the thread first, then tear down
      guard_.reset();
      io_.stop();
      if (thread_.joinable()) thread_.join();
      emu_->stop();
    }
  }
  int join(InprocBus* m, const BusUri& cfg) {
    std::lock_guard<std::mutex> lk(mu_);
    if (members_ == 0 || !timing_set_) {
      timing_ = BusTiming{cfg.bitrate, cfg.data_bitrate, cfg.worst_case_stuffing};
      timing_set_ = true;
    } else if (cfg.bitrate != timing_.bitrate) {
      throw std::runtime_error("inproc bus '" + cfg.text + "': bitrate " + std::to_string(cfg.bitrate) +
                               " differs from the bus's " + std::to_string(timing_.bitrate));
    }
    if (timing_.bitrate > 0 && !emu_) {
      emu_.emplace(io_, timing_, [this](const ScheduledFrame& s) { broadcast_from_emulation(s.frame); }, 4096);
      emu_->start();
      guard_.emplace(io_.get_executor());
      thread_ = std::thread([this] {
        ::prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);
        io_.run();
      });
    }
    for (std::size_t i = 0; i < kMaxMembers; ++i) {
      if (slots_[i].member.load() == nullptr) {
        slots_[i].member.store(m, std::memory_order_release);
        ++members_;
        return static_cast<int>(i);
      }
    }
    throw std::runtime_error("inproc bus '" + cfg.text + "': more than 64 members");
  }
  void leave(int slot) noexcept {
    std::lock_guard<std::mutex> lk(mu_);
    auto& s = slots_[static_cast<std::size_t>(slot)];
    s.member.store(nullptr, std::memory_order_release);
    while (s.active.load(std::memory_order_acquire) != 0) std::this_thread::yield();  // senders inside
    --members_;
  }
  [[nodiscard]] std::size_t members() const {
    std::lock_guard<std::mutex> lk(mu_);
    return members_;
  }
  bool emulated() const noexcept { return timing_.bitrate > 0; }
  bool submit(const CanFrame& f) noexcept { return emu_ && emu_->submit(f); }

  // real-time: lock-free broadcast to every member except `except_slot`.
  void broadcast(const CanFrame& f, int except_slot) noexcept {
    for (std::size_t i = 0; i < kMaxMembers; ++i) {
      if (static_cast<int>(i) == except_slot) continue;
      auto& s = slots_[i];
      if (s.member.load(std::memory_order_acquire) == nullptr) continue;
      s.active.fetch_add(1, std::memory_order_acq_rel);
      if (InprocBus* m = s.member.load(std::memory_order_acquire)) m->hub_deliver(f);
      s.active.fetch_sub(1, std::memory_order_acq_rel);
    }
  }

 private:
  void broadcast_from_emulation(CanFrame f) noexcept {
    const int slot = (f.channel >> 8) & 0x3F;
    f.channel = static_cast<std::uint16_t>(f.channel & 0xFFU);
    f.timestamp_ns = realtime_now_ns();
    broadcast(f, slot);
  }
  struct Slot {
    std::atomic<InprocBus*> member{nullptr};
    std::atomic<int> active{0};
  };
  std::string name_;
  mutable std::mutex mu_;
  std::array<Slot, kMaxMembers> slots_{};
  std::size_t members_ = 0;
  BusTiming timing_{};
  bool timing_set_ = false;
  boost::asio::io_context io_{1};
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> guard_;
  std::thread thread_;
  std::optional<detail::EmulatedTransmitter> emu_;
};

namespace {
std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, std::weak_ptr<InprocHub>>& registry() {
  static std::map<std::string, std::weak_ptr<InprocHub>> r;
  return r;
}
std::shared_ptr<InprocHub> hub_for(const std::string& name) {
  std::lock_guard<std::mutex> lk(registry_mutex());
  auto& w = registry()[name];
  auto h = w.lock();
  if (!h) {
    h = std::make_shared<InprocHub>(name);
    w = h;
  }
  return h;
}
}  // namespace

std::size_t inproc_member_count(const std::string& name) {
  std::shared_ptr<InprocHub> h;
  {
    std::lock_guard<std::mutex> lk(registry_mutex());
    auto it = registry().find(name);
    if (it == registry().end()) return 0;
    h = it->second.lock();
  }
  return h ? h->members() : 0;
}

struct InprocBus::Impl {
  explicit Impl(boost::asio::io_context& io, std::size_t cap) : inbound(cap), efd_desc(io) {}
  std::shared_ptr<InprocHub> hub;
  int slot = -1;
  MpmcQueue<CanFrame> inbound;  // frames for the callback path (drained on the event loop)
  int efd = -1;
  boost::asio::posix::stream_descriptor efd_desc;
  std::uint64_t efd_buf = 0;
  std::atomic<bool> open{false};
};

InprocBus::InprocBus(const BusUri& uri, BusOptions options) : Bus(uri.text, options), cfg_(uri) {
  impl_ = std::make_unique<Impl>(io(), options.rx_queue_capacity);
  set_bitrate(cfg_.bitrate);
}

InprocBus::~InprocBus() { close(); }

bool InprocBus::is_open() const noexcept { return impl_->open.load(); }

void InprocBus::open() {
  if (is_open()) return;
  auto& m = *impl_;
  m.efd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (m.efd < 0) throw std::runtime_error("inproc bus '" + cfg_.text + "': eventfd() failed");
  m.efd_desc.assign(m.efd);
  m.open.store(true);
  arm_read();
  start_loop();
  try {
    m.hub = hub_for(cfg_.name);
    m.slot = m.hub->join(this, cfg_);
  } catch (...) {
    m.hub.reset();
    close();
    throw;
  }
}

void InprocBus::arm_read() {
  impl_->efd_desc.async_wait(boost::asio::posix::stream_descriptor::wait_read, [this](const boost::system::error_code& ec) {
    auto& m = *impl_;
    if (ec || !m.open.load()) return;
    [[maybe_unused]] const auto r = ::read(m.efd, &m.efd_buf, sizeof m.efd_buf);
    CanFrame f;
    while (m.inbound.try_pop(f)) deliver(f);
    arm_read();
  });
}

void InprocBus::close() noexcept {
  auto& m = *impl_;
  if (m.hub && m.slot >= 0) m.hub->leave(m.slot);
  m.slot = -1;
  m.hub.reset();
  if (!m.open.exchange(false)) return;
  stop_loop();
  boost::system::error_code ec;
  m.efd_desc.cancel(ec);
  m.efd_desc.close(ec);
  m.efd = -1;
}

void InprocBus::hub_deliver(const CanFrame& frame) noexcept {
  auto& m = *impl_;
  if (frame.fd && !cfg_.fd) return;
  if (has_callback()) {
    if (!m.inbound.try_push(frame)) {
      count_dropped();
      return;
    }
    const std::uint64_t one = 1;
    [[maybe_unused]] const auto w = ::write(m.efd, &one, sizeof one);
  } else {
    deliver(frame);
  }
}

SendResult InprocBus::send(const CanFrame& frame) noexcept {
  auto& m = *impl_;
  if (!is_open() || !m.hub) return SendResult::kNotOpen;
  if ((frame.fd && !cfg_.fd) || frame.dlc > (frame.fd ? 64 : 8)) return SendResult::kInvalidFrame;
  CanFrame f = frame;
  if (m.hub->emulated()) {
    f.channel = static_cast<std::uint16_t>((static_cast<unsigned>(m.slot) << 8) | cfg_.node);
    if (!m.hub->submit(f)) {
      count_tx_dropped();
      return SendResult::kWouldBlock;
    }
    count_tx();
    return SendResult::kOk;
  }
  f.channel = cfg_.node;
  f.timestamp_ns = realtime_now_ns();
  m.hub->broadcast(f, m.slot);
  count_tx();
  record_load(monotonic_now_ns(), f);
  return SendResult::kOk;
}

}  // namespace finhil::hil_io
