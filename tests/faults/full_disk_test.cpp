// A full disk (a 64 KiB tmpfs): every record is written under a temporary name and renamed only when complete;
// the error names the path, the bytes written and ENOSPC; the run is marked incomplete (run.json complete:
// false) and the reporter refuses to score it. Needs root for mount(2); skips without it.
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "finhil/bench/records_writer.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/reports/atomic_file.hpp"
#include "finhil/reports/records.hpp"
#include "finhil/reports/score.hpp"

namespace fs = std::filesystem;
namespace fb = finhil::bench;
namespace fr = finhil::reports;

namespace {

// A tmpfs of `size` mounted on a fresh directory, unmounted and removed at the end.
class SmallDisk {
 public:
  explicit SmallDisk(const char* size) {
    char tmpl[] = "/tmp/finhil_full_disk_XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) return;
    dir_ = tmpl;
    const std::string opts = std::string("size=") + size + ",mode=0755";
    if (::mount("tmpfs", tmpl, "tmpfs", 0, opts.c_str()) == 0) mounted_ = true;
    else why_ = std::string("mount -t tmpfs: ") + std::strerror(errno);
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
    std::error_code ec;
    if (!dir_.empty()) fs::remove_all(dir_, ec);
  }
  SmallDisk(const SmallDisk&) = delete;
  SmallDisk& operator=(const SmallDisk&) = delete;
  [[nodiscard]] bool mounted() const { return mounted_; }
  [[nodiscard]] const std::string& why() const { return why_; }
  [[nodiscard]] const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
  bool mounted_ = false;
  std::string why_;
};

// Files whose name is a temporary of write_file_atomic / AtomicFile (".NAME.tmp.RANDOM").
int temporaries(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) ++n;
  return n;
}

}  // namespace

TEST(FullDisk, StreamedFileIsNeverLeftUnderItsFinalName) {
  SmallDisk disk("64k");
  if (!disk.mounted()) GTEST_SKIP() << disk.why();
  const fs::path dest = disk.dir() / "can.log";
  fr::AtomicFile f(dest);
  const std::string line(100, 'x');
  int accepted = 0;
  while (f.write(line) && accepted < 100000) ++accepted;  // 10 MB > 64 KiB: the disk fills up
  EXPECT_LT(accepted, 100000);
  EXPECT_EQ(f.error(), ENOSPC);
  EXPECT_FALSE(f.write(line)) << "writes after the first failure are refused";
  try {
    f.commit();
    FAIL() << "commit() of a file that hit ENOSPC succeeded";
  } catch (const fr::WriteError& e) {
    EXPECT_EQ(e.error(), ENOSPC);
    EXPECT_EQ(e.path(), dest);
    EXPECT_GT(e.bytes(), 0U);
    EXPECT_LE(e.bytes(), 64U * 1024U);
    const std::string what = e.what();
    EXPECT_NE(what.find(dest.string()), std::string::npos) << what;
    EXPECT_NE(what.find("ENOSPC"), std::string::npos) << what;
    EXPECT_NE(what.find(std::to_string(e.bytes()) + " bytes"), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(dest));
  EXPECT_EQ(temporaries(disk.dir()), 0);
}

TEST(FullDisk, RunRecordsAreMarkedIncompleteAndNotScored) {
  SmallDisk disk("64k");
  if (!disk.mounted()) GTEST_SKIP() << disk.why();
  const fb::Suite suite = fb::load_suite(std::string(FINHIL_SOURCE_DIR) + "/scenarios/paper.yaml");
  const fb::RunSpec& spec = suite.runs[0];
  const fs::path dir = disk.dir() / "run";
  fb::reset_run_dir(dir);
  fb::RunData d;
  for (int k = 0; k < 2000; ++k) {  // ~2000 rows of timeseries.csv: several hundred KiB
    finhil::msg::TruthSample s;
    s.t_s(k * 1e-3);
    s.theta_m(0.1 * k);
    s.omega_m(1.0 / (k + 1));
    d.truth.push_back(s);
  }
  d.bus = fb::BusStats{};
  fb::RunOutcome o;
  o.outcome = "completed";
  try {
    fb::write_run_records(dir, spec, d, o, {}, false);
    FAIL() << "write_run_records on a full disk succeeded";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("records incomplete: ", 0), 0U) << what;
    EXPECT_NE(what.find((dir / "timeseries.csv").string()), std::string::npos) << what;
    EXPECT_NE(what.find("ENOSPC"), std::string::npos) << what;
    EXPECT_NE(what.find(" bytes"), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(dir / "timeseries.csv"));
  EXPECT_EQ(temporaries(disk.dir()), 0);
  ASSERT_TRUE(fs::exists(dir / "run.json")) << "the incomplete-run marker fits once the temporary is gone";
  const auto run = fr::read_json(dir / "run.json");
  EXPECT_EQ(run["complete"], false);
  EXPECT_EQ(run["outcome"], "error");
  EXPECT_NE(run["error"].get<std::string>().find("ENOSPC"), std::string::npos);
  const fr::ScoredRun scored = fr::score_run(dir);
  EXPECT_EQ(scored.verdict, fr::Verdict::error);
  ASSERT_FALSE(scored.reasons.empty());
  EXPECT_NE(scored.reasons[0].find("records incomplete"), std::string::npos) << scored.reasons[0];
}

TEST(FullDisk, CompleteRunSaysSo) {
  char tmpl[] = "/tmp/finhil_complete_XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl), nullptr);
  const fs::path dir = fs::path(tmpl) / "run";
  fb::reset_run_dir(dir);
  const fb::Suite suite = fb::load_suite(std::string(FINHIL_SOURCE_DIR) + "/scenarios/paper.yaml");
  fb::RunData d;
  fb::RunOutcome o;
  o.outcome = "completed";
  fb::write_run_records(dir, suite.runs[0], d, o, {}, false);
  EXPECT_EQ(fr::read_json(dir / "run.json")["complete"], true);
  fs::remove_all(tmpl);
}
