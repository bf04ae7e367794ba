// Unit tests of finhil::dds: resolution rules, profile loading failures, in-process round trips, isolation.
// (CTest runs each TEST in its own process — gtest_discover_tests — so each may load its own profile file.)
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <set>
#include <string>
#include <thread>

#include <finhil/dds/dds.hpp>
#include <finhil/dds/node_host.hpp>

#include "samples.hpp"

namespace fd = finhil::dds;
using namespace std::chrono_literals;

namespace {
std::string temp_file(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / (name + "." + std::to_string(::getpid()) + ".xml");
  std::ofstream(p) << text;
  return p.string();
}
std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
const std::string kRepoProfile = "config/dds/localhost.xml";  // tests run in the project source dir
const std::string kRepoLan = "config/dds/lan.xml";

fd::ParticipantOptions opts(const std::string& partition, int domain = -1) {
  fd::ParticipantOptions o;
  o.partition = partition;
  o.domain_id = domain;
  o.name = "test_dds";
  return o;
}
std::string unique(const std::string& what) { return what + "-" + std::to_string(::getpid()); }
}  // namespace

TEST(DdsResolve, DomainIdExplicitEnvDefaultAndInvalid) {
  ::unsetenv("FINHIL_DDS_DOMAIN");
  EXPECT_EQ(fd::resolve_domain_id(-1), 42);
  EXPECT_EQ(fd::resolve_domain_id(7), 7);
  ::setenv("FINHIL_DDS_DOMAIN", "101", 1);
  EXPECT_EQ(fd::resolve_domain_id(-1), 101);
  EXPECT_EQ(fd::resolve_domain_id(3), 3);  // explicit wins
  ::setenv("FINHIL_DDS_DOMAIN", "12x", 1);
  try {
    fd::resolve_domain_id(-1);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("FINHIL_DDS_DOMAIN=12x"), std::string::npos) << e.what();
  }
  ::setenv("FINHIL_DDS_DOMAIN", "233", 1);
  EXPECT_THROW(fd::resolve_domain_id(-1), std::runtime_error);
  EXPECT_THROW(fd::resolve_domain_id(500), std::runtime_error);
  ::unsetenv("FINHIL_DDS_DOMAIN");
}

TEST(DdsResolve, ProfileExplicitThenEnvThenBuiltInDefault) {
  ::unsetenv("FINHIL_DDS_PROFILE");
  EXPECT_EQ(fd::resolve_profile_file(""), fd::default_source_profile());
  EXPECT_TRUE(std::filesystem::is_regular_file(fd::default_source_profile()));
  EXPECT_EQ(std::filesystem::path(fd::default_install_profile()).filename(), "localhost.xml");
  ::setenv("FINHIL_DDS_PROFILE", "/some/where.xml", 1);
  EXPECT_EQ(fd::resolve_profile_file(""), "/some/where.xml");
  EXPECT_EQ(fd::resolve_profile_file("/explicit.xml"), "/explicit.xml");
  ::unsetenv("FINHIL_DDS_PROFILE");
}

TEST(DdsResolve, PartitionExplicitEnvDefault) {
  ::unsetenv("FINHIL_DDS_PARTITION");
  EXPECT_EQ(fd::resolve_partition(""), "finhil");
  ::setenv("FINHIL_DDS_PARTITION", "group7", 1);
  EXPECT_EQ(fd::resolve_partition(""), "group7");
  EXPECT_EQ(fd::resolve_partition("mine"), "mine");
  ::unsetenv("FINHIL_DDS_PARTITION");
}

TEST(DdsProfile, EnvSubstitutionAndMissingVariableNamesFileAndVariable) {
  const auto f = temp_file("subst", "<a>${FINHIL_TEST_IFACE}</a><b>$x {y}</b>");
  ::setenv("FINHIL_TEST_IFACE", "10.1.2.3", 1);
  EXPECT_EQ(fd::read_profile_text(f), "<a>10.1.2.3</a><b>$x {y}</b>");
  ::unsetenv("FINHIL_TEST_IFACE");
  try {
    fd::read_profile_text(f);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("FINHIL_TEST_IFACE"), std::string::npos) << m;
    EXPECT_NE(m.find(f), std::string::npos) << m;
  }
  std::filesystem::remove(f);
}

TEST(DdsProfile, MissingFileFailsNamingIt) {
  try {
    fd::ParticipantOptions o = opts("x");
    o.profile_file = "/nonexistent/finhil-profile.xml";
    fd::Participant p(o);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/finhil-profile.xml"), std::string::npos) << e.what();
  }
}

TEST(DdsProfile, MalformedXmlFailsNamingIt) {
  const auto f = temp_file("broken", "<dds><profiles><participant profile_name=\"finhil_participant\">");
  fd::ParticipantOptions o = opts("x");
  o.profile_file = f;
  try {
    fd::Participant p(o);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
  }
  std::filesystem::remove(f);
}

TEST(DdsProfile, BuiltinTransportsAreRefused) {
  // A valid profile that keeps Fast DDS's builtin transports (would use every interface): must be refused.
  std::string text = slurp(kRepoProfile);
  const std::string off = "<useBuiltinTransports>false</useBuiltinTransports>";
  const auto pos = text.find(off);
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, off.size(), "<useBuiltinTransports>true</useBuiltinTransports>");
  const auto f = temp_file("builtin", text);
  fd::ParticipantOptions o = opts("x");
  o.profile_file = f;
  try {
    fd::Participant p(o);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("useBuiltinTransports"), std::string::npos) << m;
    EXPECT_NE(m.find(f), std::string::npos) << m;
  }
  std::filesystem::remove(f);
}

TEST(DdsProfile, LocalhostAndLanDefineTheSameTopicQos) {
  const std::string marker = "<!-- ======== topic QoS";
  const std::string a = slurp(kRepoProfile), b = slurp(kRepoLan);
  ASSERT_NE(a.find(marker), std::string::npos);
  ASSERT_NE(b.find(marker), std::string::npos);
  EXPECT_EQ(a.substr(a.find(marker)), b.substr(b.find(marker)));
  for (std::string_view t : fd::kAllTopics) {
    EXPECT_NE(a.find("<data_writer profile_name=\"" + std::string(t) + "\">"), std::string::npos) << t;
    EXPECT_NE(a.find("<data_reader profile_name=\"" + std::string(t) + "\">"), std::string::npos) << t;
  }
}

TEST(DdsProfile, LanProfileNeedsItsInterfaceAndLoadsWithIt) {
  ::unsetenv("FINHIL_DDS_INTERFACE");
  fd::ParticipantOptions o = opts(unique("lan"));
  o.profile_file = kRepoLan;
  try {
    fd::Participant p(o);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("FINHIL_DDS_INTERFACE"), std::string::npos) << e.what();
  }
  ::setenv("FINHIL_DDS_INTERFACE", "127.0.0.1", 1);  // loopback: stays within the network rule
  fd::Participant p(o);
  fd::PlanWriter w(p);
  fd::PlanReader r(p);
  ASSERT_TRUE(w.write(fd::test::make_plan("lan-run")));
  ASSERT_TRUE(r.wait_for_data(5s));
  const auto got = r.take_all();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], fd::test::make_plan("lan-run"));
}

TEST(DdsEndpoints, EveryTopicHasWriterAndReaderProfiles) {
  fd::Participant p(opts(unique("all")));
  EXPECT_EQ(p.profile_file(), fd::default_source_profile());
  EXPECT_EQ(p.domain_id(), 42);
  fd::PlanWriter w1(p);
  fd::PlanReader r1(p);
  fd::RunControlWriter w2(p);
  fd::RunControlReader r2(p);
  fd::TruthWriter w3(p);
  fd::TruthReader r3(p);
  fd::TelemetryWriter w4(p);
  fd::TelemetryReader r4(p);
  fd::DesignWriter w5(p);
  fd::DesignReader r5(p);
  fd::StatusWriter w6(p);
  fd::StatusReader r6(p);
  fd::ResultWriter w7(p);
  fd::ResultReader r7(p);
  fd::LoadCommandWriter w8(p);
  fd::LoadCommandReader r8(p);
  EXPECT_EQ(w1.topic(), "finhil/plan");
  EXPECT_EQ(r8.topic(), "finhil/load_command");
  EXPECT_THROW(fd::Writer<finhil::msg::Plan>(p, "finhil/no_such_topic"), std::runtime_error);
}

TEST(DdsEndpoints, PlanAndTelemetryRoundTripInProcess) {
  fd::Participant p(opts(unique("rt")));
  fd::PlanWriter pw(p);
  fd::TelemetryWriter tw(p);
  fd::TelemetryReader tr(p);
  ASSERT_TRUE(pw.write(fd::test::make_plan("rt-run")));  // before the reader exists: transient-local
  fd::PlanReader pr(p);
  ASSERT_TRUE(tw.wait_for_matched(1, 5s));
  ASSERT_TRUE(pr.wait_for_data(5s));
  const auto plans = pr.take_all();
  ASSERT_EQ(plans.size(), 1u);
  EXPECT_EQ(plans[0], fd::test::make_plan("rt-run"));
  EXPECT_EQ(plans[0].plant_card_yaml().size(), 3000u);
  for (std::uint32_t b = 0; b < 5; ++b) ASSERT_TRUE(tw.write(fd::test::make_telemetry("rt-run", b)));
  std::vector<finhil::msg::TelemetryBatch> got;
  for (int i = 0; i < 100 && got.size() < 5; ++i) {
    tr.wait_for_data(100ms);
    for (auto& s : tr.take_all()) got.push_back(std::move(s));
  }
  ASSERT_EQ(got.size(), 5u);
  for (std::uint32_t b = 0; b < 5; ++b) EXPECT_EQ(got[b], fd::test::make_telemetry("rt-run", b));  // in order
}

TEST(DdsEndpoints, OversizedKeyIsRefusedNotCrashing) {
  fd::Participant p(opts(unique("key")));
  fd::PlanWriter w(p);
  EXPECT_FALSE(w.write(fd::test::make_plan(std::string(300, 'k'))));
  EXPECT_TRUE(w.write(fd::test::make_plan(std::string(255, 'k'))));
}

TEST(DdsIsolation, PartitionsAndDomainsDoNotMix) {
  const std::string a = unique("iso-a"), b = unique("iso-b");
  fd::Participant pa(opts(a));
  fd::Participant pb(opts(b));          // same domain, other partition
  fd::Participant pc(opts(a, 43));      // same partition, other domain
  fd::Participant pa2(opts(a));         // same domain and partition
  fd::PlanWriter w(pa);
  fd::PlanReader rb(pb), rc(pc), ra(pa2);
  ASSERT_TRUE(w.write(fd::test::make_plan("iso")));
  ASSERT_TRUE(ra.wait_for_data(5s));   // the same run group gets it...
  EXPECT_EQ(ra.take_all().size(), 1u);
  EXPECT_FALSE(rb.wait_for_data(1500ms));  // ...other partitions and domains never do
  EXPECT_FALSE(rc.wait_for_data(10ms));
  EXPECT_EQ(rb.matched(), 0);
  EXPECT_EQ(rc.matched(), 0);
  EXPECT_EQ(w.matched(), 1);
}

TEST(DdsEndpoints, OnDataCallbackAndMatchHooks) {
  std::mutex m;
  std::vector<std::uint32_t> indices;
  int matched_now = 0;
  fd::Participant p(opts(unique("cb")));
  fd::ReaderHooks<finhil::msg::TruthBatch> h;
  h.on_data = [&](const finhil::msg::TruthBatch& t, const fd::SampleMeta& meta) {
    std::lock_guard<std::mutex> lock(m);
    if (meta.source_timestamp_ns > 0) indices.push_back(t.batch_index());
  };
  h.on_subscription_matched = [&](const fd::MatchedStatus& s) {
    std::lock_guard<std::mutex> lock(m);
    matched_now = s.current_count;
  };
  fd::TruthReader r(p, std::move(h));
  fd::TruthWriter w(p);
  ASSERT_TRUE(w.wait_for_matched(1, 5s));
  for (std::uint32_t i = 0; i < 10; ++i) {
    finhil::msg::TruthBatch t;
    t.run_id("cb");
    t.batch_index(i);
    t.samples().resize(3);
    ASSERT_TRUE(w.write(t));
  }
  ASSERT_TRUE(w.wait_for_acknowledgments(5s));
  for (int i = 0; i < 200; ++i) {
    {
      std::lock_guard<std::mutex> lock(m);
      if (indices.size() >= 10) break;
    }
    std::this_thread::sleep_for(10ms);
  }
  std::lock_guard<std::mutex> lock(m);
  ASSERT_EQ(indices.size(), 10u);
  for (std::uint32_t i = 0; i < 10; ++i) EXPECT_EQ(indices[i], i);
  EXPECT_EQ(matched_now, 1);
  EXPECT_TRUE(r.take_all().empty());  // the callback consumed everything
}

TEST(DdsProfile, FastDdsDefaultProfileFileCannotShadowFinhilProfiles) {
  // A stray Fast DDS default file defining "finhil_participant" with builtin transports must not win.
  std::string text = slurp(kRepoProfile);
  const std::string off = "<useBuiltinTransports>false</useBuiltinTransports>";
  text.replace(text.find(off), off.size(), "<useBuiltinTransports>true</useBuiltinTransports>");
  const auto f = temp_file("stray-default", text);
  ::setenv("FASTRTPS_DEFAULT_PROFILES_FILE", f.c_str(), 1);
  EXPECT_NO_THROW({
    fd::Participant p(opts(unique("shadow")));
    fd::PlanWriter w(p);
  });
  ::unsetenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  std::filesystem::remove(f);
}

TEST(DdsEndpoints, StatusDeadlineMissedIsReportedOnBothSides) {
  // Status: offered deadline 500 ms, requested 1 s. One sample then silence: both hooks must fire.
  std::atomic<std::uint32_t> offered{0}, requested{0};
  fd::Participant p(opts(unique("deadline")));
  fd::WriterHooks wh;
  wh.on_offered_deadline_missed = [&](const fd::DeadlineStatus& s) { offered = s.total_count; };
  fd::ReaderHooks<finhil::msg::NodeStatus> rh;
  rh.on_requested_deadline_missed = [&](const fd::DeadlineStatus& s) { requested = s.total_count; };
  rh.on_data = [](const finhil::msg::NodeStatus&, const fd::SampleMeta&) {};
  fd::StatusReader r(p, std::move(rh));
  fd::StatusWriter w(p, std::move(wh));
  ASSERT_TRUE(w.wait_for_matched(1, 5s));
  finhil::msg::NodeStatus s;
  s.node_name("stalled-node");
  ASSERT_TRUE(w.write(s));
  for (int i = 0; i < 500 && (offered == 0 || requested == 0); ++i) std::this_thread::sleep_for(10ms);
  EXPECT_GE(offered.load(), 1u);
  EXPECT_GE(requested.load(), 1u);
}

TEST(DdsEndpoints, RunResultsOfBothNodesOfEveryRunSurviveTheDocumentedHistory) {
  // Plant and controller each publish one RunResult per run. RunResult is keyed by (run_id, node_name), so a
  // reader with the documented QoS (KEEP_LAST 1 per instance) holds both even when it reads only after all of
  // them were written; keyed by run_id alone, the second result of a run would replace the first.
  fd::Participant plant_p(opts(unique("results")));
  fd::Participant ctl_p(opts(unique("results")));
  fd::Participant bench_p(opts(unique("results")));
  fd::ResultWriter plant_w(plant_p);
  fd::ResultWriter ctl_w(ctl_p);
  fd::ResultReader r(bench_p);
  ASSERT_TRUE(plant_w.wait_for_matched(1, 5s));
  ASSERT_TRUE(ctl_w.wait_for_matched(1, 5s));
  constexpr int kRuns = 8;
  for (int run = 0; run < kRuns; ++run) {
    for (auto* w : {&plant_w, &ctl_w}) {
      finhil::msg::RunResult res;
      res.run_id("run-" + std::to_string(run));
      res.node_name(w == &plant_w ? "plant" : "controller");
      res.outcome(finhil::msg::OUTCOME_COMPLETED);
      res.run_token(0x1000u + static_cast<std::uint64_t>(run));
      ASSERT_TRUE(w->write(res));
    }
  }
  ASSERT_TRUE(plant_w.wait_for_acknowledgments(5s));
  ASSERT_TRUE(ctl_w.wait_for_acknowledgments(5s));
  std::set<std::string> got;
  for (const auto& res : r.take_all()) {
    EXPECT_EQ(res.run_token(), 0x1000u + std::stoul(res.run_id().substr(4)));
    got.insert(res.run_id() + "/" + res.node_name().to_string());
  }
  EXPECT_EQ(got.size(), 2u * kRuns) << "results lost: the reader's history of depth 1 is per (run_id, node_name)";
}

TEST(DdsNodeHost, NodeNameLongerThanItsIdlBoundIsRefusedAtSetup) {
  fd::NodeHostConfig c;
  c.node_name = "plant-rig-12";  // 12 bytes: NodeStatus::node_name is string<11>
  c.dds = opts(unique("names"));
  try {
    fd::NodeHost h(c);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("plant-rig-12"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("string<11>"), std::string::npos) << e.what();
  }
}
