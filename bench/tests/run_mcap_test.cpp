// run.mcap from a synthetic run directory (bench/run_mcap.hpp): message counts per channel, the two time bases
// (lockstep: SYNC ticks; real time: wall time since tick 0), CDR payloads that Fast DDS decodes back, JSON rows
// without empty cells, a malformed can.log named and no run.mcap left. Parsed with the MCAP test reader
// (hil_io/mcap/tests/mcap_test_reader.hpp), which also checks CRCs, indexes and the summary.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <limits>
#include <stdexcept>
#include <string>

#include <finhil/msg/finhilPubSubTypes.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "finhil/bench/run_mcap.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "finhil/hil_io/codec.hpp"
#include "mcap_test_reader.hpp"

namespace {

namespace fs = std::filesystem;
namespace mt = finhil::mcap::test;
using namespace finhil;

void require(bool ok, const char* what) {
  if (!ok) throw std::runtime_error(std::string("test setup: ") + what);
}

constexpr std::int64_t kWall0 = 1'700'000'000'000'000'000;  // wall time of SYNC tick 0 [ns] (µs in can.log)

struct RunDir {
  fs::path dir;
  bench::RunSpec spec;
  bench::RunData data;

  explicit RunDir(const std::string& name, bench::TimeMode mode) {
    dir = fs::temp_directory_path() / ("finhil_run_mcap_test_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    spec.plan.run_id = "r-" + name;
    spec.plan.suite = "s";
    spec.plan.scenario = "c";
    spec.plan.time_mode = mode;
    spec.plan.control_period_s = 1e-3;
    spec.plan.duration_s = 3e-3;
    for (int k = 0; k < 3; ++k) {
      msg::TruthSample t;
      t.t_s(1e-3 * k);
      t.theta_m(0.5 + k);
      data.truth.push_back(t);
    }
    for (int k = 0; k < 2; ++k) {  // no controller sample at tick 2: empty cells in timeseries.csv
      msg::TelemetrySample e;
      e.t_s(1e-3 * k);
      e.u_c(1.25 * (k + 1));
      e.y_omega_m(std::numeric_limits<double>::quiet_NaN());
      data.telemetry.push_back(e);
    }
    msg::Design des;
    des.run_id(spec.plan.run_id);
    des.controller("robust_full_state");
    des.json("{}");
    data.design = des;
    msg::NodeStatus st;
    st.node_name("plant");
    st.lateness_p99_us(12.5);
    data.status["plant"] = st;
    msg::RunResult r;
    r.node_name("plant");
    r.t_end_s(3e-3);
    data.results.push_back(r);
    std::ofstream(dir / "timeseries.csv") << bench::timeseries_csv(data.truth, data.telemetry, 1e-3);
    // can.log: a heartbeat before the first SYNC, SYNC 0, AMP_CMD, SYNC 1, AMP_CMD, an id outside the DBC.
    hil_io::CandumpLogWriter w((dir / "can.log").string(), "vcan0");
    auto put = [&](hil_io::CanFrame f, std::int64_t wall) {
      f.timestamp_ns = wall;
      require(w.write(f), "can.log write");
    };
    hil_io::CanFrame f;
    hil_io::HeartbeatFrame hb;
    hb.node = hil_io::NodeId::kActuator;
    require(hil_io::encode(hb, f) == hil_io::EncodeStatus::kOk, "encode HB");
    put(f, kWall0 - 2'000'000);
    for (std::uint32_t tick = 0; tick < 2; ++tick) {
      require(hil_io::encode(hil_io::SyncFrame{static_cast<std::uint8_t>(tick), tick, 1e-3}, f) == hil_io::EncodeStatus::kOk,
              "encode SYNC");
      put(f, kWall0 + 1'500'000 * tick);  // real time: SYNC 1 comes 0.5 ms late
      hil_io::AmplifierCommand a;
      a.counter = static_cast<std::uint8_t>(tick);
      a.enable = true;
      a.u_c_V = 1.25;
      require(hil_io::encode(a, f) == hil_io::EncodeStatus::kOk, "encode AMP_CMD");
      put(f, kWall0 + 1'500'000 * tick + 200'000);
    }
    hil_io::CanFrame unknown;
    unknown.id = 0x7FF;
    unknown.dlc = 2;
    unknown.data[0] = 0xAB;
    put(unknown, kWall0 + 2'000'000);
    w.flush();
  }
  ~RunDir() { fs::remove_all(dir); }

  mt::Parsed read() const {
    std::ifstream in(dir / "run.mcap", std::ios::binary);
    return mt::parse(mt::Bytes(std::istreambuf_iterator<char>(in), {}));
  }
};

std::map<std::string, std::vector<const mt::Msg*>> by_topic(const mt::Parsed& p) {
  std::map<std::string, std::vector<const mt::Msg*>> out;
  for (const auto& m : p.messages) out[p.channels.at(m.channel).topic].push_back(&m);
  return out;
}

nlohmann::json json_of(const mt::Msg& m) { return nlohmann::json::parse(std::string(m.data.begin(), m.data.end())); }

TEST(RunMcap, LockstepChannelsCountsAndSimulatedTime) {
  RunDir r("lockstep", bench::TimeMode::kLockstep);
  const bench::McapSummary sum = bench::write_run_mcap(r.dir, r.spec, r.data);
  const mt::Parsed p = r.read();
  EXPECT_EQ(sum.bytes, fs::file_size(r.dir / "run.mcap"));
  EXPECT_EQ(sum.messages, p.messages.size());
  auto t = by_topic(p);
  EXPECT_EQ(t["/finhil/plan"].size(), 1U);
  EXPECT_EQ(t["/finhil/design"].size(), 1U);
  EXPECT_EQ(t["/finhil/truth"].size(), 3U);
  EXPECT_EQ(t["/finhil/telemetry"].size(), 2U);
  EXPECT_EQ(t["/finhil/status"].size(), 1U);
  EXPECT_EQ(t["/finhil/result"].size(), 1U);
  EXPECT_EQ(t["/timeseries"].size(), 3U);
  EXPECT_EQ(t["/can/frames"].size(), 6U);
  EXPECT_EQ(t["/can/signals/SYNC"].size(), 2U);
  EXPECT_EQ(t["/can/signals/AMP_CMD"].size(), 2U);
  EXPECT_EQ(t["/can/signals/HB_ACTUATOR"].size(), 1U);
  EXPECT_EQ(sum.per_topic.at("/can/frames"), 6U);
  for (const auto& [id, ch] : p.channels) {
    EXPECT_EQ(ch.metadata.at("time_base"), "simulated") << ch.topic;
    if (ch.topic.rfind("/finhil/", 0) == 0) {
      EXPECT_EQ(ch.encoding, "cdr");
      EXPECT_EQ(p.schema_names.at(ch.schema_id).rfind("finhil::msg::", 0), 0U) << ch.topic;
    } else {
      EXPECT_EQ(ch.encoding, "json");
    }
  }
  // CAN log time = the last SYNC's tick × period; publish time = can.log's wall time.
  const auto& can = t["/can/frames"];
  const std::uint64_t want_log[] = {0, 0, 0, 1'000'000, 1'000'000, 1'000'000};
  const std::int64_t want_wall[] = {kWall0 - 2'000'000, kWall0, kWall0 + 200'000, kWall0 + 1'500'000,
                                    kWall0 + 1'700'000, kWall0 + 2'000'000};
  for (std::size_t i = 0; i < can.size(); ++i) {
    EXPECT_EQ(can[i]->log_time, want_log[i]) << i;
    EXPECT_EQ(can[i]->publish_time, static_cast<std::uint64_t>(want_wall[i])) << i;
    EXPECT_EQ(json_of(*can[i])["bus_time_ns"].get<std::int64_t>(), want_wall[i]) << i;
  }
  EXPECT_EQ(json_of(*can[5])["id"], 0x7FF);
  EXPECT_EQ(json_of(*can[5])["data"], (nlohmann::json{0xAB, 0}));
  const nlohmann::json sync1 = json_of(*t["/can/signals/SYNC"][1]);
  EXPECT_EQ(sync1["Sync_Tick"], 1);
  EXPECT_TRUE(sync1["valid"]);
  EXPECT_DOUBLE_EQ(json_of(*t["/can/signals/AMP_CMD"][0])["Amp_Uc"].get<double>(), 1.25);
  // CDR as on the wire: encapsulation header CDR_LE, and Fast DDS decodes it back.
  const mt::Msg& truth2 = *t["/finhil/truth"][2];
  ASSERT_GE(truth2.data.size(), 4U);
  EXPECT_EQ(truth2.data[0], 0x00);
  EXPECT_EQ(truth2.data[1], 0x01);
  msg::TruthSamplePubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(truth2.data.size()));
  std::copy(truth2.data.begin(), truth2.data.end(), payload.data);
  payload.length = static_cast<std::uint32_t>(truth2.data.size());
  msg::TruthSample back;
  ASSERT_TRUE(type.deserialize(&payload, &back));
  EXPECT_DOUBLE_EQ(back.theta_m(), 2.5);
  EXPECT_EQ(truth2.log_time, 2'000'000U);
  // Timeseries rows: keys = columns, empty cells absent.
  const nlohmann::json row0 = json_of(*t["/timeseries"][0]), row2 = json_of(*t["/timeseries"][2]);
  EXPECT_DOUBLE_EQ(row0["u_c_V"].get<double>(), 1.25);
  EXPECT_FALSE(row0.contains("y_omega_m_radps"));
  EXPECT_FALSE(row2.contains("u_c_V"));
  EXPECT_DOUBLE_EQ(row2["theta_m_rad"].get<double>(), 2.5);
}

TEST(RunMcap, RealtimeCanTimeIsWallSinceTickZero) {
  RunDir r("realtime", bench::TimeMode::kRealtime);
  r.data.design.reset();  // e.g. an external controller: no Design sample
  (void)bench::write_run_mcap(r.dir, r.spec, r.data);
  const mt::Parsed p = r.read();
  auto t = by_topic(p);
  EXPECT_TRUE(t["/finhil/design"].empty());
  const auto& can = t["/can/frames"];
  ASSERT_EQ(can.size(), 6U);
  const std::uint64_t want_log[] = {0, 0, 200'000, 1'500'000, 1'700'000, 2'000'000};  // before tick 0: 0
  for (std::size_t i = 0; i < can.size(); ++i) EXPECT_EQ(can[i]->log_time, want_log[i]) << i;
  EXPECT_EQ(p.channels.begin()->second.metadata.at("time_base"), "run");
}

TEST(RunMcap, MalformedCanLogIsNamedAndLeavesNoFile) {
  RunDir r("malformed", bench::TimeMode::kLockstep);
  std::ofstream(r.dir / "can.log", std::ios::app) << "(1700000000.000000) vcan0 XYZ#zz\n";
  try {
    (void)bench::write_run_mcap(r.dir, r.spec, r.data);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("can.log"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("malformed"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(r.dir / "run.mcap"));
}

}  // namespace
