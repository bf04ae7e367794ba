// DisturbanceSchedule: load segments switch, flow ramps continue from the value in force.
#include <gtest/gtest.h>

#include <stdexcept>

#include "finhil/plant/disturbance_schedule.hpp"

namespace fp = finhil::plant;

TEST(DisturbanceSchedule, NominalBeforeTheFirstSegment) {
  const fp::LoadParams nominal;  // eq14, U = 15
  const fp::DisturbanceSchedule s(nominal);
  const fp::Disturbance d = s.at(3.0);
  EXPECT_EQ(d.model, fp::LoadModel::kEq14);
  EXPECT_EQ(d.d, nominal.d);
  EXPECT_EQ(d.U, 15.0);
  EXPECT_EQ(d.extra_torque, 0.0);
}

TEST(DisturbanceSchedule, LoadSegmentsApplyFromTheirStartTime) {
  fp::LoadSegment a;
  a.t_start = 0.5;
  a.model = fp::LoadModel::kEq15;
  a.d = {0.1, 0.2, 0.3, 0.4, 0.5};
  fp::LoadSegment b;
  b.t_start = 1.0;
  b.extra_torque = 7.0;
  b.d = {0.05, -0.5, 0, 0, 0};
  const fp::DisturbanceSchedule s(fp::LoadParams{}, {a, b});
  EXPECT_EQ(s.at(0.4999).model, fp::LoadModel::kEq14);
  EXPECT_EQ(s.at(0.4999).d[0], 0.0756);
  EXPECT_EQ(s.at(0.5).model, fp::LoadModel::kEq15);
  EXPECT_EQ(s.at(0.75).d[4], 0.5);
  EXPECT_EQ(s.at(0.75).extra_torque, 0.0);
  EXPECT_EQ(s.at(1.0).extra_torque, 7.0);
  EXPECT_EQ(s.at(1.0).model, fp::LoadModel::kEq14);
  EXPECT_EQ(s.at(100.0).d[1], -0.5);
}

TEST(DisturbanceSchedule, FlowRampsLinearlyFromTheValueInForce) {
  // 15 → ramp to 20 over 1 s starting at t=1; at t=1.5 (U = 17.5) a new ramp to 10 over 0.5 s starts.
  const fp::DisturbanceSchedule s(fp::LoadParams{}, {}, {{1.0, 20.0, 1.0}, {1.5, 10.0, 0.5}, {3.0, 12.0, 0.0}});
  EXPECT_DOUBLE_EQ(s.at(0.9).U, 15.0);
  EXPECT_DOUBLE_EQ(s.at(1.0).U, 15.0);
  EXPECT_DOUBLE_EQ(s.at(1.25).U, 16.25);
  EXPECT_DOUBLE_EQ(s.at(1.5).U, 17.5);  // continuous at the switch
  EXPECT_DOUBLE_EQ(s.at(1.75).U, 13.75);
  EXPECT_DOUBLE_EQ(s.at(2.0).U, 10.0);
  EXPECT_DOUBLE_EQ(s.at(2.9).U, 10.0);
  EXPECT_DOUBLE_EQ(s.at(3.0).U, 12.0);  // a step
  EXPECT_DOUBLE_EQ(s.flow_speed(10.0), 12.0);
}

TEST(DisturbanceSchedule, RejectsBadSegments) {
  EXPECT_THROW(fp::DisturbanceSchedule(fp::LoadParams{}, {}, {{1.0, 20.0, -1.0}}), std::invalid_argument);
  EXPECT_THROW(fp::DisturbanceSchedule(fp::LoadParams{}, {}, {{1.0, -2.0, 0.0}}), std::invalid_argument);
  EXPECT_THROW(fp::DisturbanceSchedule(fp::LoadParams{}, {}, {{2.0, 20.0, 0.0}, {1.0, 20.0, 0.0}}),
               std::invalid_argument);
  fp::LoadSegment a, b;
  a.t_start = 2.0;
  b.t_start = 1.0;
  EXPECT_THROW(fp::DisturbanceSchedule(fp::LoadParams{}, {a, b}), std::invalid_argument);
}
