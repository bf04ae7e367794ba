// The cross-process certificate cache: make_design through a CertificateStore (a stored proof is re-checked
// before it is used; a tampered one is recomputed; another parameter is another key) and the file-backed store
// (atomic 0600 files, entries of another build or key ignored, corrupt files ignored).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "finhil/certificate_cache/file_store.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
namespace fs = std::filesystem;

namespace {

finhil::plant::PlantParams card() { return finhil::plant::load_plant_card("config/plant/reference_fin.yaml"); }

struct MemoryStore final : CertificateStore {
  std::map<std::string, std::string> entries;
  int loads = 0, saves = 0;
  std::optional<std::string> load(const std::string& key) override {
    ++loads;
    const auto it = entries.find(key);
    return it == entries.end() ? std::nullopt : std::optional<std::string>(it->second);
  }
  void save(const std::string& key, const std::string& text) override {
    ++saves;
    entries[key] = text;
  }
};

Design full_state(const ParamMap& params, CertificateStore* store) {
  return make_design("robust_full_state", card(), params, 1e-3, paper_reference(RefAxis::kFin), store);
}

// design.json without the fields that say how the proof was obtained (wall time, cache states).
nlohmann::json comparable(const Design& d) {
  nlohmann::json j = nlohmann::json::parse(design_to_json(d));
  j["certificate"].erase("cache");
  j["certificate"]["proof"].erase("cache");
  j["certificate"]["proof"].erase("compute_s");
  return j;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("finhil-cert-cache-test-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(d);
  return d;
}

}  // namespace

TEST(CertificateCache, ASecondDesignHitsAndGivesTheSameDesign) {
  MemoryStore store;
  const Design off = full_state({}, nullptr);
  EXPECT_EQ(off.certificate_cache, "off");
  const Design first = full_state({}, &store);
  EXPECT_EQ(first.certificate_cache, "miss");
  ASSERT_GT(store.saves, 0);
  const int saved = store.saves;
  const Design second = full_state({}, &store);
  EXPECT_EQ(second.certificate_cache, "hit");
  EXPECT_EQ(store.saves, saved);  // nothing new to store
  EXPECT_EQ(comparable(second), comparable(first));
  EXPECT_EQ(comparable(first), comparable(off));
  EXPECT_EQ(nlohmann::json::parse(design_to_json(second))["certificate"]["cache"], "hit");
}

TEST(CertificateCache, ATamperedEntryIsRecheckedAndRecomputed) {
  MemoryStore store;
  const Design first = full_state({}, &store);
  ASSERT_EQ(first.certificate, CertificateKind::kSampledEllipsoid);
  // A smaller level c claims a tighter set: the stored check no longer proves it (or gives other numbers).
  for (auto& [key, text] : store.entries) {
    nlohmann::json j = nlohmann::json::parse(text);
    j["c"] = 0.5 * j["c"].get<double>();
    j["bound_motor_rad"] = j["bound_motor_rad"].get<double>() * std::sqrt(0.5);
    j["bound_velocity_radps"] = j["bound_velocity_radps"].get<double>() * std::sqrt(0.5);
    text = j.dump();
  }
  const Design tampered = full_state({}, &store);
  EXPECT_EQ(tampered.certificate_cache, "miss");
  EXPECT_EQ(comparable(tampered), comparable(first));  // the honest set, recomputed
  // An entry that names another key, and garbage, are ignored too.
  for (auto& [key, text] : store.entries) {
    nlohmann::json j = nlohmann::json::parse(text);
    j["key"] = "full_state-0000000000000000";
    text = j.dump();
  }
  EXPECT_EQ(full_state({}, &store).certificate_cache, "miss");
  for (auto& [key, text] : store.entries) text = "{not json";
  EXPECT_EQ(full_state({}, &store).certificate_cache, "miss");
  EXPECT_EQ(full_state({}, &store).certificate_cache, "hit");  // the recomputed proofs were stored again
}

TEST(CertificateCache, AugmentedLoopsHitToo) {
  for (const auto& [controller, params] :
       std::vector<std::pair<std::string, ParamMap>>{{"robust_observer", {{"variant", "reduced"}}},
                                                    {"robust_output", {{"gamma_rule", "cone"}}}}) {
    SCOPED_TRACE(controller);
    MemoryStore store;
    const auto ref = paper_reference(RefAxis::kFin);
    const Design first = make_design(controller, card(), params, 1e-3, ref, &store);
    ASSERT_EQ(first.certificate, CertificateKind::kSampledEllipsoid);
    EXPECT_EQ(first.certificate_cache, "miss");
    const Design second = make_design(controller, card(), params, 1e-3, ref, &store);
    EXPECT_EQ(second.certificate_cache, "hit");
    EXPECT_EQ(comparable(second), comparable(first));
    // a tampered level is re-checked and recomputed
    for (auto& [key, text] : store.entries) {
      nlohmann::json j = nlohmann::json::parse(text);
      j["c"] = 0.25 * j["c"].get<double>();
      text = j.dump();
    }
    const Design third = make_design(controller, card(), params, 1e-3, ref, &store);
    EXPECT_EQ(third.certificate_cache, "miss");
    EXPECT_EQ(comparable(third), comparable(first));
  }
}

TEST(CertificateCache, AChangedParameterMisses) {
  MemoryStore store;
  (void)full_state({}, &store);
  EXPECT_EQ(full_state({{"kappa", "0.9"}}, &store).certificate_cache, "miss");
  EXPECT_EQ(full_state({{"kappa", "0.9"}}, &store).certificate_cache, "hit");
}

TEST(CertificateFileStore, AtomicPrivateFilesKeyedByBuildAndKey) {
  const fs::path dir = fresh_dir("store");
  finhil::certificate_cache::FileCertificateStore a(dir / "sub", "build A");
  EXPECT_EQ(a.load("k1"), std::nullopt);
  a.save("k1", "proof one");
  a.save("k2", "proof two");
  EXPECT_EQ(a.load("k1"), std::optional<std::string>("proof one"));
  EXPECT_EQ(a.load("k2"), std::optional<std::string>("proof two"));
  struct stat st {};
  ASSERT_EQ(::stat(a.file_for("k1").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir / "sub")) {
    ++files;
    EXPECT_EQ(e.path().filename().string().rfind("cert-", 0), 0u) << e.path();  // no temporaries left
  }
  EXPECT_EQ(files, 2);
  // Another build (version, revision) never sees this build's entries.
  finhil::certificate_cache::FileCertificateStore b(dir / "sub", "build B");
  EXPECT_EQ(b.load("k1"), std::nullopt);
  // An entry copied under another key's file name names its own key: ignored.
  fs::copy_file(a.file_for("k2"), a.file_for("k1"), fs::copy_options::overwrite_existing);
  EXPECT_EQ(a.load("k1"), std::nullopt);
  // A corrupt file is ignored, and the next save replaces it.
  std::ofstream(a.file_for("k2"), std::ios::trunc) << "{\"schema\": ";
  EXPECT_EQ(a.load("k2"), std::nullopt);
  a.save("k2", "proof two again");
  EXPECT_EQ(a.load("k2"), std::optional<std::string>("proof two again"));
  fs::remove_all(dir);
}

TEST(CertificateFileStore, DirectoryFromTheEnvironment) {
  ::setenv("FINHIL_CACHE_DIR", "/tmp/finhil-x", 1);
  EXPECT_EQ(finhil::certificate_cache::default_dir(), std::optional<fs::path>("/tmp/finhil-x"));
  ::unsetenv("FINHIL_CACHE_DIR");
  ::setenv("XDG_CACHE_HOME", "/tmp/xdg", 1);
  EXPECT_EQ(finhil::certificate_cache::default_dir(), std::optional<fs::path>("/tmp/xdg/finhil"));
  ::unsetenv("XDG_CACHE_HOME");
  ::setenv("HOME", "/tmp/home", 1);
  EXPECT_EQ(finhil::certificate_cache::default_dir(), std::optional<fs::path>("/tmp/home/.cache/finhil"));
  ::setenv("FINHIL_NO_CACHE", "1", 1);
  EXPECT_TRUE(finhil::certificate_cache::disabled_by_env());
  EXPECT_EQ(finhil::certificate_cache::open_default(false), nullptr);
  ::setenv("FINHIL_NO_CACHE", "0", 1);
  EXPECT_FALSE(finhil::certificate_cache::disabled_by_env());
  EXPECT_NE(finhil::certificate_cache::open_default(false), nullptr);
  EXPECT_EQ(finhil::certificate_cache::open_default(true), nullptr);
  ::unsetenv("FINHIL_NO_CACHE");
  EXPECT_NE(finhil::certificate_cache::build_identity().find("finhil "), std::string::npos);
}
