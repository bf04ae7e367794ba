// Bus integrity check (bus_integrity.hpp): clean lockstep and real-time traffic of the contract raise nothing;
// a second AMP_CMD sender that follows the controller's counter (+10 V, +0.3 V offset), duplicates, off-schedule
// frames and a flood are flagged with the first offending frame; foreign ids are reported, not flagged; ids the
// plan's can_faults act on are exempt. Synthetic, seeded traffic: deterministic.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "finhil/bench/bus_integrity.hpp"
#include "finhil/hil_io/codec.hpp"

namespace fb = finhil::bench;
namespace hio = finhil::hil_io;

namespace {

constexpr std::int64_t kT0 = 1'700'000'000'000'000'000;
constexpr std::int64_t kPeriodNs = 1'000'000;

// The traffic of `ticks` control periods as plant and controller send it: (SYNC in lockstep,) POT, TACH, FIN_CMD,
// AMP_CMD every tick, ACT_STATUS every 10, heartbeats every 100. Real time: receive stamps with seeded jitter of
// up to ±`jitter_ns`.
struct Traffic {
  bool lockstep = true;
  std::int64_t jitter_ns = 0;
  std::uint32_t seed = 1;
  std::uint8_t c_sync = 0, c_pot = 0, c_tach = 0, c_fin = 0, c_amp = 0, c_st = 0;
  std::vector<hio::CanFrame> frames;

  static std::uint8_t next(std::uint8_t& c) {
    const std::uint8_t v = c;
    c = static_cast<std::uint8_t>((c + 1) % 15);
    return v;
  }
  void push(hio::CanFrame f, std::int64_t t) {
    f.timestamp_ns = t;
    frames.push_back(f);
  }
  void run(std::uint32_t ticks, double u_c = 1.0) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<std::int64_t> jit(-jitter_ns, jitter_ns);
    for (std::uint32_t k = 0; k < ticks; ++k) {
      const std::int64_t t = kT0 + static_cast<std::int64_t>(k) * kPeriodNs + (jitter_ns > 0 ? jit(rng) : 0);
      hio::CanFrame f;
      hio::PotentiometerFrame pot;
      pot.counter = next(c_pot);
      pot.tick = static_cast<std::uint16_t>(k);
      (void)hio::encode(pot, f);
      push(f, t);
      hio::TachometerFrame tach;
      tach.counter = next(c_tach);
      tach.tick = static_cast<std::uint16_t>(k);
      (void)hio::encode(tach, f);
      push(f, t + 10'000);
      hio::FinCommandFrame fin;
      fin.counter = next(c_fin);
      fin.tick = static_cast<std::uint16_t>(k);
      (void)hio::encode(fin, f);
      push(f, t + 20'000);
      if (k % 10 == 0) {
        hio::ActuatorStatusFrame st;
        st.counter = next(c_st);
        st.tick = static_cast<std::uint16_t>(k);
        (void)hio::encode(st, f);
        push(f, t + 30'000);
      }
      if (k % 100 == 0) {
        (void)hio::encode(hio::HeartbeatFrame{hio::NodeId::kActuator, hio::NmtState::kOperational}, f);
        push(f, t + 40'000);
        (void)hio::encode(hio::HeartbeatFrame{hio::NodeId::kController, hio::NmtState::kOperational}, f);
        push(f, t + 45'000);
      }
      if (lockstep) {
        hio::SyncFrame s;
        s.counter = next(c_sync);
        s.tick = k;
        s.period_s = 1e-3;
        (void)hio::encode(s, f);
        push(f, t + 50'000);
      }
      hio::AmplifierCommand a;
      a.counter = next(c_amp);
      a.enable = true;
      a.tick = static_cast<std::uint16_t>(k);
      a.u_c_V = u_c;
      (void)hio::encode(a, f);
      push(f, t + 300'000);
    }
  }
};

fb::IntegritySchedule schedule(bool lockstep) {
  fb::IntegritySchedule s;
  s.lockstep = lockstep;
  s.period_s = 1e-3;
  return s;
}

fb::BusIntegrityReport check(const std::vector<hio::CanFrame>& frames, const fb::IntegritySchedule& s) {
  fb::BusIntegrityMonitor m(s);
  for (const auto& f : frames) m.on_frame(f);
  return m.report();
}

// A rogue AMP_CMD sender on the same bus: after every `every`-th controller command it sends one of its own with
// the next counter (as it read the controller's), the same tick and its own voltage.
std::vector<hio::CanFrame> with_rogue(const std::vector<hio::CanFrame>& in, double u_c, int every) {
  std::vector<hio::CanFrame> out;
  int n = 0;
  for (const auto& f : in) {
    out.push_back(f);
    if (f.id != hio::can_id::kAmplifierCommand || ++n % every != 0) continue;
    hio::AmplifierCommand a;
    EXPECT_EQ(hio::decode(f, a), hio::DecodeStatus::kOk) << "test traffic";
    a.counter = static_cast<std::uint8_t>((a.counter + 1) % 15);
    a.u_c_V = u_c;
    hio::CanFrame r;
    (void)hio::encode(a, r);
    r.timestamp_ns = f.timestamp_ns + 100'000;
    out.push_back(r);
  }
  return out;
}

}  // namespace

TEST(BusIntegrity, CleanLockstepAndRealTimeRaiseNothing) {
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    Traffic lock;
    lock.seed = seed;
    lock.run(3000);
    const auto r = check(lock.frames, schedule(true));
    EXPECT_TRUE(r.ok()) << "lockstep seed " << seed << ": " << (r.first ? r.first->text() : "");
    EXPECT_EQ(r.contract_frames, lock.frames.size());
    Traffic rt;
    rt.lockstep = false;
    rt.jitter_ns = 200'000;  // ±0.2 ms receive jitter
    rt.seed = seed;
    rt.run(3000);
    const auto q = check(rt.frames, schedule(false));
    EXPECT_TRUE(q.ok()) << "real time seed " << seed << ": " << (q.first ? q.first->text() : "");
    EXPECT_EQ(q.foreign_frames, 0u);
  }
}

TEST(BusIntegrity, RogueTenVoltSenderWithTheRightCounterIsFlagged) {
  for (bool lockstep : {true, false}) {
    Traffic t;
    t.lockstep = lockstep;
    t.run(500);
    const auto r = check(with_rogue(t.frames, 10.0, 50), schedule(lockstep));
    ASSERT_FALSE(r.ok()) << (lockstep ? "lockstep" : "real time");
    ASSERT_TRUE(r.first);
    EXPECT_EQ(r.first->id, hio::can_id::kAmplifierCommand);
    EXPECT_EQ(r.first->message, "AMP_CMD");
    EXPECT_NE(r.first->why.find("second sender"), std::string::npos) << r.first->text();
    EXPECT_GE(r.violations, 9u);  // 10 injections: the controller repeats each counter (the last has no successor)
  }
}

TEST(BusIntegrity, SmallOffsetSenderIsFlaggedToo) {
  Traffic t;
  t.lockstep = false;
  t.run(500, 1.0);
  const auto r = check(with_rogue(t.frames, 1.3, 1), schedule(false));  // +0.3 V on every command
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.first->id, hio::can_id::kAmplifierCommand);
  // The first offending frame is the rogue's own or the controller's next one: both carry the repeated counter.
  EXPECT_NE(r.first->text().find("id=0x101 AMP_CMD data="), std::string::npos) << r.first->text();
}

TEST(BusIntegrity, DuplicatesAndOffScheduleFramesAreFlagged) {
  Traffic t;
  t.run(300);
  auto dup = t.frames;
  for (std::size_t i = 0; i < dup.size(); ++i)
    if (dup[i].id == hio::can_id::kPotentiometer && i > 1000) {
      dup.insert(dup.begin() + static_cast<std::ptrdiff_t>(i) + 1, dup[i]);  // the same frame twice
      break;
    }
  auto r = check(dup, schedule(true));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.first->id, hio::can_id::kPotentiometer);
  EXPECT_NE(r.first->why.find("repeated"), std::string::npos) << r.first->text();

  // A POT with a fresh counter but an old tick: off its sender's schedule.
  auto off = t.frames;
  for (std::size_t i = 0; i < off.size(); ++i)
    if (off[i].id == hio::can_id::kPotentiometer && i > 1000) {
      hio::PotentiometerFrame p;
      ASSERT_EQ(hio::decode(off[i], p), hio::DecodeStatus::kOk);
      p.counter = static_cast<std::uint8_t>((p.counter + 1) % 15);
      p.tick = static_cast<std::uint16_t>(p.tick - 20);
      hio::CanFrame f;
      (void)hio::encode(p, f);
      f.timestamp_ns = off[i].timestamp_ns + 1000;
      off.insert(off.begin() + static_cast<std::ptrdiff_t>(i) + 1, f);
      break;
    }
  r = check(off, schedule(true));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.first->why.find("backwards"), std::string::npos) << r.first->text();
}

// Lockstep: an external controller's frames before the first SYNC (pre-run, e.g. enabled early) are not on the
// run's time base (SYNC tick 0 for all of them): the rate is not judged there, the pre-run checks judge them.
TEST(BusIntegrity, LockstepFramesBeforeTheFirstSyncAreNotRateChecked) {
  Traffic t;
  t.run(500);
  std::vector<hio::CanFrame> pre;
  const auto first = std::find_if(t.frames.begin(), t.frames.end(),
                                  [](const hio::CanFrame& f) { return f.id == hio::can_id::kAmplifierCommand; });
  ASSERT_NE(first, t.frames.end());
  hio::AmplifierCommand a;
  ASSERT_EQ(hio::decode(*first, a), hio::DecodeStatus::kOk);
  const int c0 = a.counter;
  for (int i = 10; i >= 1; --i) {
    a.counter = static_cast<std::uint8_t>(((c0 - i) % 15 + 15) % 15);
    a.tick = 0;
    hio::CanFrame f;
    (void)hio::encode(a, f);
    f.timestamp_ns = t.frames.front().timestamp_ns - i * 1'000'000;
    pre.push_back(f);
  }
  // Only AMP_CMD frames before the run's first SYNC: the run's own traffic follows.
  pre.insert(pre.end(), t.frames.begin(), t.frames.end());
  const auto r = check(pre, schedule(true));
  EXPECT_TRUE(r.ok()) << (r.first ? r.first->text() : "");
}

// A controller stalled for 100 ms catches up: its loop runs every missed tick back to back (kCatchUp), so the
// bus sees 100 AMP_CMD frames within half a millisecond (a tumbling 100 ms window opened at the burst counted 200).
// More frames than ticks elapsed never happen: no finding.
TEST(BusIntegrity, RealTimeCatchUpAfterAStallIsNotASecondSender) {
  Traffic t;
  t.lockstep = false;
  t.run(3000);
  auto frames = t.frames;
  const std::int64_t t1 = frames.front().timestamp_ns + 1'000'000'000, gap = 100'000'000;
  std::int64_t k = 0;
  for (auto& f : frames)
    if (f.id == hio::can_id::kAmplifierCommand && f.timestamp_ns >= t1 && f.timestamp_ns < t1 + gap)
      f.timestamp_ns = t1 + gap - 600'000 + 5'000 * k++;  // all of them late, within half a millisecond
  ASSERT_GE(k, 95);
  std::stable_sort(frames.begin(), frames.end(),
                   [](const hio::CanFrame& a, const hio::CanFrame& b) { return a.timestamp_ns < b.timestamp_ns; });
  const auto r = check(frames, schedule(false));
  EXPECT_TRUE(r.ok()) << (r.first ? r.first->text() : "");
}

TEST(BusIntegrity, ASecondHeartbeatSenderExceedsTheSchedule) {
  Traffic t;
  t.lockstep = false;
  t.run(3000);
  auto two = t.frames;
  for (std::size_t i = 0, n = two.size(); i < n; ++i)
    if (two[i].id == 0x702) {
      auto f = two[i];
      f.timestamp_ns += 50'000'000;  // a second controller heartbeat, half a period later
      two.push_back(f);
    }
  std::stable_sort(two.begin(), two.end(),
                   [](const hio::CanFrame& a, const hio::CanFrame& b) { return a.timestamp_ns < b.timestamp_ns; });
  const auto r = check(two, schedule(false));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.first->id, 0x702u);
  EXPECT_NE(r.first->why.find("schedule allows"), std::string::npos) << r.first->text();
}

TEST(BusIntegrity, ForeignIdsAreReportedNotAnError) {
  Traffic t;
  t.run(200);
  auto f = t.frames;
  hio::CanFrame x;
  x.id = 0x555;
  x.dlc = 2;
  x.data[0] = 0xAB;
  x.timestamp_ns = kT0 + 5'000'000;
  f.insert(f.begin() + 40, x);
  const auto r = check(f, schedule(true));
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.foreign_frames, 1u);
  ASSERT_TRUE(r.first_foreign);
  EXPECT_EQ(r.first_foreign->id, 0x555u);
  EXPECT_NE(r.first_foreign->text().find("data=AB00"), std::string::npos) << r.first_foreign->text();
}

TEST(BusIntegrity, IdsThePlanInjectsFaultsOnAreExempt) {
  Traffic t;
  t.lockstep = false;
  t.run(500);
  const auto frames = with_rogue(t.frames, 10.0, 50);
  auto s = schedule(false);
  s.exempt_ids.insert(hio::can_id::kAmplifierCommand);
  const auto r = check(frames, s);
  EXPECT_TRUE(r.ok());
  EXPECT_GE(r.exempt_violations, 9u);
  s.exempt_ids.clear();
  s.exempt_all = true;
  EXPECT_TRUE(check(frames, s).ok());
}

TEST(BusIntegrity, FramesTheListenerLostAreCountedNotFlagged) {
  Traffic t;
  t.run(300);
  std::vector<hio::CanFrame> lossy;
  int pots = 0;
  for (const auto& f : t.frames)
    if (f.id != hio::can_id::kPotentiometer || ++pots < 100 || pots >= 107) lossy.push_back(f);  // 7 POT lost
  const auto r = check(lossy, schedule(true));
  EXPECT_TRUE(r.ok()) << (r.first ? r.first->text() : "");
  EXPECT_EQ(r.lost_frames, 7u);
}
