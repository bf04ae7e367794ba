// DDS-Security files (finhil::dds::security) and the secure participant's start-up checks.
// Each TEST runs in its own process (gtest_discover_tests), so each may load its own profile.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/stat.h>
#include <unistd.h>

#include <finhil/dds/dds.hpp>
#include <finhil/dds/security.hpp>
#include <finhil/dds/topics.hpp>

namespace fd = finhil::dds;
namespace sec = finhil::dds::security;
namespace fs = std::filesystem;

namespace {

constexpr int kDomain = 146;  // this test's own DDS domain

// A fresh directory under the build's temp area, removed at the end.
struct TempDir {
  fs::path path;
  TempDir() {
    static int n = 0;
    const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() / ("finhil-sec-" + std::string(t->name()) + "-" + std::to_string(::getpid()) +
                                        "-" + std::to_string(n++));
    fs::remove_all(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string str(const char* sub = nullptr) const { return sub ? (path / sub).string() : path.string(); }
};

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const std::string& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

std::string init_dir(const std::string& dir) {
  sec::InitOptions o;
  o.dir = dir;
  sec::init(o);
  return dir;
}

int mode_of(const std::string& p) {
  struct stat s {};
  EXPECT_EQ(::stat(p.c_str(), &s), 0) << p;
  return static_cast<int>(s.st_mode & 0777);
}

fd::ParticipantOptions secure_options(const std::string& dir, const char* role) {
  fd::ParticipantOptions o;
  o.domain_id = kDomain;
  o.security_dir = dir;
  o.security_role = role;
  return o;
}

bool all_ok(const std::vector<sec::CheckItem>& items) {
  for (const auto& i : items)
    if (!i.ok) return false;
  return !items.empty();
}

std::string first_failure(const std::vector<sec::CheckItem>& items) {
  for (const auto& i : items)
    if (!i.ok) return i.detail;
  return "";
}

// The profile text from the first <data_writer to the end (the topic QoS), and the transport descriptors.
std::string after(const std::string& text, const std::string& from) { return text.substr(text.find(from)); }
std::string between(const std::string& text, const std::string& a, const std::string& b) {
  const auto i = text.find(a);
  return text.substr(i, text.find(b, i) - i);
}

}  // namespace

TEST(Security, InitWritesEveryFileWithPrivateKeysPrivateAndCheckPasses) {
  TempDir d;
  sec::InitOptions o;
  o.dir = d.str();
  const auto files = sec::init(o);
  EXPECT_EQ(files.size(), 4u + 4u * std::size(sec::kRoles));
  EXPECT_EQ(mode_of(d.str()), 0700);
  EXPECT_EQ(mode_of(sec::ca_key_path(d.str())), 0600);
  for (std::string_view r : sec::kRoles) {
    EXPECT_EQ(mode_of(sec::key_path(d.str(), r)), 0600) << r;
    EXPECT_EQ(mode_of(sec::cert_path(d.str(), r)), 0644) << r;
  }
  const auto items = sec::check(d.str());
  EXPECT_TRUE(all_ok(items)) << first_failure(items);
  EXPECT_GE(items.size(), 2u + 3u * std::size(sec::kRoles));
  // S/MIME as Fast DDS reads it: multipart/signed with the XML as text/plain
  const std::string p7 = slurp(sec::permissions_path(d.str(), "bench"));
  EXPECT_NE(p7.find("multipart/signed"), std::string::npos);
  EXPECT_NE(p7.find("<subject_name>CN=finhil-bench</subject_name>"), std::string::npos);
}

TEST(Security, InitRefusesANonEmptyDirectoryUnlessForced) {
  TempDir d;
  init_dir(d.str());
  const std::string before = slurp(sec::ca_cert_path(d.str()));
  sec::InitOptions o;
  o.dir = d.str();
  try {
    sec::init(o);
    FAIL() << "init overwrote an existing directory";
  } catch (const sec::SecurityError& e) {
    EXPECT_NE(std::string(e.what()).find(d.str()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  EXPECT_EQ(slurp(sec::ca_cert_path(d.str())), before);
  o.force = true;
  sec::init(o);
  EXPECT_NE(slurp(sec::ca_cert_path(d.str())), before);  // a new CA
  EXPECT_TRUE(all_ok(sec::check(d.str())));
}

TEST(Security, OneChangedByteInSignedPermissionsFailsTheCheckNamingTheFile) {
  TempDir d;
  init_dir(d.str());
  const std::string pf = sec::permissions_path(d.str(), "plant");
  std::string text = slurp(pf);
  const auto at = text.find("finhil/truth");
  ASSERT_NE(at, std::string::npos);
  text[at + 7] = 'T';  // finhil/Truth: one byte
  spit(pf, text);
  const auto items = sec::check(d.str(), {"plant"});
  EXPECT_FALSE(all_ok(items));
  EXPECT_NE(first_failure(items).find(pf), std::string::npos) << first_failure(items);
  EXPECT_NE(first_failure(items).find("signature"), std::string::npos) << first_failure(items);
  EXPECT_NO_THROW(sec::require_valid(d.str(), "bench"));  // the other roles' files are intact
  EXPECT_THROW(sec::require_valid(d.str(), "plant"), sec::SecurityError);
}

TEST(Security, AnIdentityOfAnotherCaDoesNotChain) {
  TempDir a, b;
  init_dir(a.str());
  sec::InitOptions o;
  o.dir = b.str();
  sec::init(o);
  fs::copy_file(sec::cert_path(b.str(), "bench"), sec::cert_path(a.str(), "bench"), fs::copy_options::overwrite_existing);
  fs::copy_file(sec::key_path(b.str(), "bench"), sec::key_path(a.str(), "bench"), fs::copy_options::overwrite_existing);
  const auto items = sec::check(a.str(), {"bench"});
  EXPECT_NE(first_failure(items).find(sec::cert_path(a.str(), "bench")), std::string::npos) << first_failure(items);
  // permissions signed by another CA do not verify either
  fs::copy_file(sec::permissions_path(b.str(), "plant"), sec::permissions_path(a.str(), "plant"),
                fs::copy_options::overwrite_existing);
  EXPECT_NE(first_failure(sec::check(a.str(), {"plant"})).find(sec::permissions_path(a.str(), "plant")),
            std::string::npos);
}

TEST(Security, AKeyReadableByOthersFailsTheCheck) {
  TempDir d;
  init_dir(d.str());
  ::chmod(sec::key_path(d.str(), "controller").c_str(), 0644);
  EXPECT_NE(first_failure(sec::check(d.str(), {"controller"})).find("chmod 600"), std::string::npos);
}

TEST(Security, PermissionsGiveThePlanAndCommandTopicsToTheBenchOnly) {
  const std::string plan(fd::kTopicPlan), control(fd::kTopicRunControl);
  for (std::string_view r : sec::kRoles) {
    const auto pub = sec::publish_topics(r);
    const bool bench = r == "bench";
    EXPECT_EQ(std::find(pub.begin(), pub.end(), plan) != pub.end(), bench) << r;
    EXPECT_EQ(std::find(pub.begin(), pub.end(), control) != pub.end(), bench) << r;
  }
  EXPECT_TRUE(sec::publish_topics("observer").empty());
  EXPECT_EQ(sec::subscribe_topics("observer").size(), std::size(fd::kAllTopics));
  const std::string x = sec::permissions_xml("observer", "2020-01-01T00:00:00", "2030-01-01T00:00:00");
  EXPECT_EQ(x.find("<publish>"), std::string::npos);
  EXPECT_NE(x.find("<default>DENY</default>"), std::string::npos);
  const std::string g = sec::governance_xml();
  EXPECT_NE(g.find("<allow_unauthenticated_participants>false"), std::string::npos);
  EXPECT_NE(g.find("<min>0</min><max>232</max>"), std::string::npos);
}

TEST(Security, SecureProfileHasTheTransportsAndTopicQosOfLocalhost) {
  const std::string loc = slurp(fd::default_source_profile());
  const std::string secure = slurp(fd::default_secure_source_profile());
  ASSERT_FALSE(secure.empty());
  EXPECT_EQ(after(secure, "<data_writer"), after(loc, "<data_writer"));
  EXPECT_EQ(between(secure, "<transport_descriptors>", "</transport_descriptors>"),
            between(loc, "<transport_descriptors>", "</transport_descriptors>"));
  EXPECT_EQ(between(secure, "<userTransports>", "</builtin>"), between(loc, "<userTransports>", "</builtin>"));
  EXPECT_NE(secure.find("builtin.AES-GCM-GMAC"), std::string::npos);
}

TEST(Security, SecureParticipantStartsWithAValidDirectory) {
  TempDir d;
  init_dir(d.str());
  const fd::ParticipantOptions o = secure_options(d.str(), "bench");
  fd::Participant p(o);
  EXPECT_TRUE(p.secure());
  EXPECT_EQ(p.profile_file(), fd::default_secure_source_profile());
}

TEST(Security, SecureParticipantRefusesTamperedPermissionsNamingTheFile) {
  TempDir d;
  init_dir(d.str());
  const std::string pf = sec::permissions_path(d.str(), "bench");
  std::string text = slurp(pf);
  text[text.find("<default>DENY") + 9] = 'A';  // DENY -> AENY
  spit(pf, text);
  const fd::ParticipantOptions o = secure_options(d.str(), "bench");
  try {
    fd::Participant p(o);
    FAIL() << "a participant started with tampered permissions";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(pf), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("signature"), std::string::npos) << e.what();
  }
}

TEST(Security, ObserverCannotCreateAPlanWriter) {
  TempDir d;
  init_dir(d.str());
  const fd::ParticipantOptions o = secure_options(d.str(), "observer");
  fd::Participant p(o);
  try {
    fd::PlanWriter w(p);
    FAIL() << "the observer identity created a plan writer";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not permitted"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(fd::PlanReader r(p));
}

TEST(Security, SecureProfileWithoutSecurityDirNamesTheFlag) {
  fd::ParticipantOptions o;
  o.domain_id = kDomain;
  o.profile_file = fd::default_secure_source_profile();
  ::unsetenv("FINHIL_SECURITY_DIR");
  try {
    fd::Participant p(o);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("--security"), std::string::npos) << e.what();
  }
}

// Without finhil's own check (the profile chosen through the environment, as a user might): Fast DDS's
// Access-Permissions plugin refuses the tampered document itself, and the participant is not created.
TEST(Security, TamperedPermissionsAreRefusedByFastDdsToo) {
  TempDir d;
  init_dir(d.str());
  const std::string pf = sec::permissions_path(d.str(), "bench");
  std::string text = slurp(pf);
  text[text.find("<default>DENY") + 9] = 'A';
  spit(pf, text);
  ::setenv("FINHIL_SECURITY_DIR", d.str().c_str(), 1);
  ::setenv("FINHIL_SECURITY_ROLE", "bench", 1);
  fd::ParticipantOptions o;
  o.domain_id = kDomain;
  o.profile_file = fd::default_secure_source_profile();
  try {
    fd::Participant p(o);
    FAIL() << "Fast DDS accepted tampered permissions";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("refused its DDS-Security configuration"), std::string::npos) << e.what();
  }
}
