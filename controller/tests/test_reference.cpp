#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "finhil/controller/reference.hpp"
#include "finhil/test/alloc_guard.hpp"

using namespace finhil::controller;

namespace {
void check_derivatives(const ReferenceGenerator& g, double t0, double t1, double tol_v, double tol_a) {
  const double h = 1e-6;
  for (double t = t0; t < t1; t += (t1 - t0) / 997.0) {
    const RefSample a = g.on_axis(t - h), b = g.on_axis(t + h), c = g.on_axis(t);
    EXPECT_NEAR((b.x1 - a.x1) / (2 * h), c.x2, tol_v * (1 + std::abs(c.x2))) << "t=" << t;
    EXPECT_NEAR((b.x2 - a.x2) / (2 * h), c.x2_dot, tol_a * (1 + std::abs(c.x2_dot))) << "t=" << t;
  }
}
Reference base(RefKind k) {
  Reference r;
  r.kind = k;
  r.axis = RefAxis::kFin;
  r.amplitude_rad = 0.1;
  r.offset_rad = 0.01;
  r.frequency_hz = 2.0;
  r.frequency_end_hz = 8.0;
  r.t_start_s = 0.2;
  r.ramp_s = 0.1;
  r.hold_s = 0.3;
  r.sweep_s = 1.0;
  return r;
}
}  // namespace

TEST(Reference, AnalyticDerivativesMatchFiniteDifferences) {
  for (RefKind k : {RefKind::kConstant, RefKind::kSine, RefKind::kStep, RefKind::kChirp, RefKind::kSquare,
                    RefKind::kTrapezoid}) {
    SCOPED_TRACE(to_string(k));
    const ReferenceGenerator g(base(k), 0.01);
    check_derivatives(g, 0.0, 2.0, 1e-5, 1e-2);  // jerk jumps at edge starts: O(h·jerk) FD error
  }
}

TEST(Reference, SineIsThePapersCommandAndFinAxisDividesByGear) {
  const ReferenceGenerator m(paper_reference(RefAxis::kMotor), 0.01), f(paper_reference(RefAxis::kFin), 0.01);
  const double t = 0.0123, A = 5.0 * std::numbers::pi / 180.0, w = 2 * std::numbers::pi * 3.0;
  EXPECT_NEAR(m.motor(t).x1, A * std::sin(w * t), 1e-15);
  EXPECT_NEAR(f.motor(t).x1, A * std::sin(w * t) / 0.01, 1e-12);
  EXPECT_NEAR(f.motor(t).x2_dot, -A * w * w * std::sin(w * t) / 0.01, 1e-8);
}

TEST(Reference, StepAndTrapezoidLevels) {
  const ReferenceGenerator s(base(RefKind::kStep), 0.01);
  EXPECT_DOUBLE_EQ(s.on_axis(0.1).x1, 0.01);
  EXPECT_DOUBLE_EQ(s.on_axis(0.31).x1, 0.11);
  EXPECT_NEAR(s.on_axis(0.25).x1, 0.06, 1e-12);  // symmetric midpoint
  const ReferenceGenerator tz(base(RefKind::kTrapezoid), 0.01);
  EXPECT_DOUBLE_EQ(tz.on_axis(0.45).x1, 0.11);
  EXPECT_DOUBLE_EQ(tz.on_axis(1.0).x1, 0.01);
}

TEST(Reference, TableIsMonotoneHermite) {
  Reference r;
  r.kind = RefKind::kTable;
  r.axis = RefAxis::kMotor;
  r.table_t_s = {0.0, 0.1, 0.2, 0.5, 0.6, 1.0};
  r.table_value_rad = {0.0, 0.0, 0.2, 0.21, 0.5, 0.5};
  const ReferenceGenerator g(r, 0.01);
  double prev = -1.0;
  for (double t = 0.0; t <= 1.0; t += 1e-3) {
    const double v = g.on_axis(t).x1;
    EXPECT_GE(v, prev - 1e-15);  // monotone data → monotone interpolant, no overshoot
    EXPECT_LE(v, 0.5 + 1e-15);
    prev = v;
  }
  for (std::size_t i = 0; i < r.table_t_s.size(); ++i) EXPECT_NEAR(g.on_axis(r.table_t_s[i]).x1, r.table_value_rad[i], 1e-12);
  check_derivatives(g, 0.01, 0.99, 1e-4, 1e-2);
}

TEST(Reference, InvalidDefinitionsRejected) {
  Reference r = base(RefKind::kTable);
  r.table_t_s = {0.0, 0.0};
  r.table_value_rad = {0.0, 1.0};
  EXPECT_THROW(ReferenceGenerator(r, 0.01), DesignError);
  Reference s = base(RefKind::kSine);
  s.frequency_hz = 0.0;
  EXPECT_THROW(ReferenceGenerator(s, 0.01), DesignError);
  Reference c = base(RefKind::kChirp);
  c.sweep_s = 0.0;
  EXPECT_THROW(ReferenceGenerator(c, 0.01), DesignError);
  EXPECT_THROW((void)parse_ref_kind("triangle"), DesignError);
  EXPECT_EQ(parse_ref_axis("fin"), RefAxis::kFin);
}

TEST(Reference, EvaluationAllocatesNothing) {
  Reference r = base(RefKind::kTable);
  r.table_t_s = {0.0, 0.5, 1.0};
  r.table_value_rad = {0.0, 0.3, 0.1};
  std::vector<ReferenceGenerator> gens;
  for (RefKind k : {RefKind::kSine, RefKind::kStep, RefKind::kChirp, RefKind::kSquare, RefKind::kTrapezoid})
    gens.emplace_back(base(k), 0.01);
  gens.emplace_back(r, 0.01);
  double acc = 0.0;
  finhil::test::AllocGuard guard;
  for (const auto& g : gens)
    for (int i = 0; i < 1000; ++i) acc += g.motor(i * 1e-3).x2_dot;
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(acc));
}

// One peak for the scenario check and the actuator negotiation (bench), on the reference's own axis and on the fin.
TEST(Reference, PeakOnAxisAndFin) {
  Reference r;
  r.kind = RefKind::kSine;
  r.amplitude_rad = 0.1;
  r.offset_rad = -0.05;
  EXPECT_DOUBLE_EQ(peak_abs_fin(r, 0.01), 0.15);
  r.axis = RefAxis::kMotor;
  EXPECT_DOUBLE_EQ(peak_abs_on_axis(r), 0.15);
  EXPECT_DOUBLE_EQ(peak_abs_fin(r, 0.01), 0.0015);
  r = {};
  r.kind = RefKind::kTable;
  r.table_t_s = {0.0, 0.5, 1.0};
  r.table_value_rad = {0.0, -0.3, 0.2};
  EXPECT_DOUBLE_EQ(peak_abs_fin(r, 0.01), 0.3);
  r.offset_rad = 0.25;  // the table is shifted by the offset: peak |0.2 + 0.25|
  EXPECT_DOUBLE_EQ(peak_abs_fin(r, 0.01), 0.45);
  r = {};
  r.kind = RefKind::kConstant;
  r.offset_rad = 0.2;
  r.amplitude_rad = 5.0;  // unused by constant
  EXPECT_DOUBLE_EQ(peak_abs_fin(r, 0.01), 0.2);
}

// The table's offset applies before the first point and after the last as between them (no jump at the ends).
TEST(Reference, TableOffsetIsContinuousAtTheEnds) {
  Reference r;
  r.kind = RefKind::kTable;
  r.table_t_s = {0.1, 0.2, 0.3};
  r.table_value_rad = {0.0, 0.1, 0.1};
  r.offset_rad = 0.05;
  const ReferenceGenerator g(r, 0.01);
  EXPECT_NEAR(g.on_axis(0.0).x1, 0.05, 1e-15);
  EXPECT_NEAR(g.on_axis(0.1 + 1e-9).x1, 0.05, 1e-6);
  EXPECT_NEAR(g.on_axis(0.3 - 1e-9).x1, 0.15, 1e-6);
  EXPECT_NEAR(g.on_axis(0.5).x1, 0.15, 1e-15);
}
