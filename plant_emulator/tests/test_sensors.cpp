// Sensors: quantisation, calibration errors, noise statistics, reproducibility by seed, fault hooks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "finhil/plant/fin_actuator.hpp"
#include "finhil/plant/sensor_calibration.hpp"

namespace fp = finhil::plant;

namespace {
fp::PlantState fin_at(double theta_L, double gear = 0.01) {
  fp::PlantState x;
  x.theta_L = theta_L;
  x.theta_m = theta_L / gear;
  return x;
}
}  // namespace

TEST(Sensors, GeneratorMatchesReferenceXoshiro256StarStar) {
  // Expected values from an independent Python implementation of splitmix64 seeding + xoshiro256**,
  // uniform = (u64 >> 11) · 2^-53. Pins the stream across compilers and standard libraries.
  fp::Sensors s0({}, {}, 0.01, 0);
  EXPECT_EQ(s0.next_uniform(), 0x1.33d8be6d96ebep-1);
  EXPECT_EQ(s0.next_uniform(), 0x1.7edc3ef092ac8p-1);
  EXPECT_EQ(s0.next_uniform(), 0x1.a5f849d4933e0p-4);
  EXPECT_EQ(s0.next_uniform(), 0x1.aa9653c498b4ap-2);
  fp::Sensors s42({}, {}, 0.01, 42);
  EXPECT_EQ(s42.next_uniform(), 0x1.5780b2e0c2ec0p-4);
  EXPECT_EQ(s42.next_uniform(), 0x1.84136619b444ep-2);
  EXPECT_EQ(s42.next_uniform(), 0x1.5c2ea66473c93p-1);
  EXPECT_EQ(s42.next_uniform(), 0x1.d9715a8e0766cp-1);
}

TEST(Sensors, PotQuantisesToHalfAnLsbWithoutNoise) {
  fp::PotentiometerParams pot;  // 12 bits over ±35°
  fp::Sensors s(pot, {}, 0.01, 1);
  const double lsb = fp::pot_lsb(pot);
  EXPECT_DOUBLE_EQ(lsb, (pot.range_max - pot.range_min) / 4095.0);
  int distinct = 0;
  std::uint32_t last = 0xFFFFFFFF;
  for (int i = 0; i <= 2000; ++i) {
    const double th = -0.6 + 1.2 * i / 2000.0;
    const fp::PotReading r = s.sample_pot(fin_at(th));
    ASSERT_FALSE(r.out_of_range);
    ASSERT_LE(std::fabs(r.angle - th), 0.5 * lsb + 1e-15) << th;
    ASSERT_EQ(r.counts, static_cast<std::uint32_t>(std::nearbyint((th - pot.range_min) / lsb)));
    ASSERT_EQ(r.fin_angle, r.angle);
    distinct += r.counts != last;
    last = r.counts;
  }
  EXPECT_GT(distinct, 1000);
  // Out of range saturates and flags.
  const fp::PotReading hi = s.sample_pot(fin_at(0.7));
  EXPECT_TRUE(hi.out_of_range);
  EXPECT_EQ(hi.counts, 4095U);
  const fp::PotReading lo = s.sample_pot(fin_at(-0.7));
  EXPECT_TRUE(lo.out_of_range);
  EXPECT_EQ(lo.counts, 0U);
  // Fewer bits → coarser.
  fp::PotentiometerParams p4 = pot;
  p4.adc_bits = 4;
  fp::Sensors s4(p4, {}, 0.01, 1);
  EXPECT_NEAR(s4.sample_pot(fin_at(0.01)).angle, pot.range_min + 8 * (1.2217304763960306 / 15.0), 1e-12);
}

TEST(Sensors, PotOffsetGainErrorAndMotorShaft) {
  fp::PotentiometerParams pot;
  pot.adc_bits = 20;
  pot.offset = 0.01;
  pot.gain_error = 0.02;
  fp::Sensors s(pot, {}, 0.01, 1);
  const double th = 0.3;
  EXPECT_NEAR(s.sample_pot(fin_at(th)).angle, th * 1.02 + 0.01, fp::pot_lsb(pot));
  // Motor-shaft pot: range in motor rad, fin_angle = angle · K1 K2.
  fp::PotentiometerParams pm;
  pm.shaft = fp::PotentiometerParams::Shaft::kMotor;
  pm.range_min = -60.0;
  pm.range_max = 60.0;
  pm.adc_bits = 16;
  fp::Sensors sm(pm, {}, 0.01, 1);
  const fp::PotReading r = sm.sample_pot(fin_at(0.2));  // θ_m = 20 rad
  EXPECT_NEAR(r.angle, 20.0, fp::pot_lsb(pm));
  EXPECT_DOUBLE_EQ(r.fin_angle, r.angle * 0.01);
}

TEST(Sensors, PotNoiseStatistics) {
  fp::PotentiometerParams pot;
  pot.adc_bits = 20;  // LSB ≪ σ
  pot.noise_sigma = 0.005;
  fp::Sensors s(pot, {}, 0.01, 12345);
  const int N = 40000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < N; ++i) {
    const double e = s.sample_pot(fin_at(0.1)).angle - 0.1;
    sum += e;
    sum2 += e * e;
  }
  const double mean = sum / N;
  const double sd = std::sqrt(sum2 / N - mean * mean);
  EXPECT_LT(std::fabs(mean), 4.0 * pot.noise_sigma / std::sqrt(N));
  EXPECT_NEAR(sd, pot.noise_sigma, 0.03 * pot.noise_sigma);
}

TEST(Sensors, TachScaleQuantisationRangeAndNoise) {
  fp::TachometerParams tach;  // 3 V/krpm, ±10 V, 12 bits
  fp::Sensors s({}, tach, 0.01, 7);
  const double kv = fp::tach_volts_per_radps(tach);
  EXPECT_NEAR(kv, 3.0 / (1000.0 * 2.0 * std::numbers::pi / 60.0), 1e-15);
  const double lsb = fp::tach_lsb_omega(tach);
  EXPECT_NEAR(lsb, 10.0 / 2048.0 / kv, 1e-15);
  for (double w : {-300.0, -12.3, 0.0, 0.01, 55.5, 300.0}) {
    fp::PlantState x;
    x.omega_m = w;
    const fp::TachReading r = s.sample_tach(x);
    EXPECT_TRUE(r.valid);
    EXPECT_FALSE(r.out_of_range);
    EXPECT_LE(std::fabs(r.omega_m - w), 0.5 * lsb + 1e-12) << w;
  }
  fp::PlantState fast;
  fast.omega_m = 500.0;  // 14.3 V > 10 V
  const fp::TachReading sat = s.sample_tach(fast);
  EXPECT_TRUE(sat.out_of_range);
  EXPECT_EQ(sat.counts, 2047);
  fast.omega_m = -500.0;
  EXPECT_EQ(s.sample_tach(fast).counts, -2048);
  // Noise in volts.
  fp::TachometerParams tn = tach;
  tn.adc_bits = 20;
  tn.noise_sigma = 0.02;
  fp::Sensors sn({}, tn, 0.01, 99);
  double sum = 0, sum2 = 0;
  const int N = 40000;
  fp::PlantState x;
  x.omega_m = 100.0;
  for (int i = 0; i < N; ++i) {
    const double ev = (sn.sample_tach(x).omega_m - 100.0) * kv;
    sum += ev;
    sum2 += ev * ev;
  }
  EXPECT_NEAR(std::sqrt(sum2 / N - (sum / N) * (sum / N)), 0.02, 0.03 * 0.02);
}

TEST(Sensors, TachRippleFollowsMotorAngle) {
  fp::TachometerParams tach;
  tach.adc_bits = 20;
  tach.ripple_amplitude = 0.05;
  tach.ripple_per_rev = 12.0;
  fp::Sensors s({}, tach, 0.01, 7);
  const double kv = fp::tach_volts_per_radps(tach);
  double vmax = -1, vmin = 1;
  for (int i = 0; i < 1000; ++i) {
    fp::PlantState x;
    x.omega_m = 50.0;
    x.theta_m = 2.0 * std::numbers::pi * i / 1000.0;
    const double dv = (s.sample_tach(x).omega_m - 50.0) * kv;
    EXPECT_NEAR(dv, 0.05 * std::sin(12.0 * x.theta_m), 2e-5);
    vmax = std::max(vmax, dv);
    vmin = std::min(vmin, dv);
  }
  EXPECT_NEAR(vmax, 0.05, 1e-4);
  EXPECT_NEAR(vmin, -0.05, 1e-4);
}

TEST(Sensors, BitForBitReproducibleBySeed) {
  fp::PotentiometerParams pot;
  pot.noise_sigma = 0.003;
  fp::TachometerParams tach;
  tach.noise_sigma = 0.05;
  auto run = [&](std::uint64_t seed) {
    fp::Sensors s(pot, tach, 0.01, seed);
    std::vector<double> v;
    for (int i = 0; i < 500; ++i) {
      const fp::PlantState x = fin_at(0.001 * i);
      v.push_back(s.sample_pot(x).angle);
      fp::PlantState y = x;
      y.omega_m = 10.0 + i;
      v.push_back(s.sample_tach(y).omega_m);
      v.push_back(s.next_normal());
    }
    return v;
  };
  const auto a = run(2024), b = run(2024), c = run(2025);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
  EXPECT_NE(std::memcmp(a.data(), c.data(), a.size() * sizeof(double)), 0);
  // reseed() restarts the stream.
  fp::Sensors s(pot, tach, 0.01, 5);
  const double n1 = s.next_normal();
  (void)s.next_normal();
  s.reseed(5);
  EXPECT_EQ(s.next_normal(), n1);
}

TEST(Sensors, FaultHooksStuckBurstLossAndStreamContinuity) {
  fp::PotentiometerParams pot;
  pot.noise_sigma = 1e-3;
  pot.adc_bits = 16;
  fp::TachometerParams tach;
  tach.noise_sigma = 0.01;
  tach.adc_bits = 16;
  fp::Sensors faulty(pot, tach, 0.01, 77), clean(pot, tach, 0.01, 77);
  fp::PlantState x = fin_at(0.2);
  x.omega_m = 80.0;
  fp::SensorFaults f;
  f.pot_stuck = true;
  f.pot_stuck_value = -0.1;
  f.tach_loss = true;
  faulty.set_faults(f);
  for (int i = 0; i < 10; ++i) {
    const fp::PotReading r = faulty.sample_pot(x);
    EXPECT_NEAR(r.angle, -0.1, fp::pot_lsb(pot));
    const fp::TachReading t = faulty.sample_tach(x);
    EXPECT_FALSE(t.valid);
    EXPECT_EQ(t.counts, 0);
    (void)clean.sample_pot(x);
    (void)clean.sample_tach(x);
  }
  // Tach stuck.
  f = {};
  f.tach_stuck = true;
  f.tach_stuck_value = 12.0;
  faulty.set_faults(f);
  EXPECT_NEAR(faulty.sample_tach(x).omega_m, 12.0, fp::tach_lsb_omega(tach));
  (void)clean.sample_tach(x);
  // Noise bursts raise the spread.
  f = {};
  f.pot_noise_burst_sigma = 0.02;
  f.tach_noise_burst_sigma = 5.0;
  faulty.set_faults(f);
  double s2p = 0, s2t = 0, c2p = 0, c2t = 0;
  for (int i = 0; i < 2000; ++i) {
    s2p += std::pow(faulty.sample_pot(x).angle - 0.2, 2);
    s2t += std::pow(faulty.sample_tach(x).omega_m - 80.0, 2);
    c2p += std::pow(clean.sample_pot(x).angle - 0.2, 2);
    c2t += std::pow(clean.sample_tach(x).omega_m - 80.0, 2);
  }
  EXPECT_NEAR(std::sqrt(s2p / 2000), std::hypot(0.02, 1e-3), 0.1 * 0.02);
  EXPECT_GT(s2p, 50.0 * c2p);
  EXPECT_GT(s2t, 50.0 * c2t);
  // After clearing, the readings equal those of the sensor that never had a fault (same stream).
  faulty.clear_faults();
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(faulty.sample_pot(x).counts, clean.sample_pot(x).counts);
    EXPECT_EQ(faulty.sample_tach(x).counts, clean.sample_tach(x).counts);
  }
}

TEST(Sensors, AbsentTachometerIsInvalid) {
  fp::TachometerParams tach;
  tach.present = false;
  fp::Sensors s({}, tach, 0.01, 1);
  fp::PlantState x;
  x.omega_m = 10.0;
  const fp::TachReading r = s.sample_tach(x);
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.omega_m, 0.0);
}
