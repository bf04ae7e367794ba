#pragma once
// The file-backed controller::CertificateStore (docs/controllers.md, "Certificate cache"): one file per proof in
// $FINHIL_CACHE_DIR, else $XDG_CACHE_HOME/finhil, else $HOME/.cache/finhil. Every entry carries the full key
// (the proof's input hash plus this build's identity: finhil version and git revision, and the executable's size
// and mtime when the tree was dirty), so another build never reuses it. Files are written atomically (O_EXCL
// temporary, mode 0600, rename); an entry that cannot be read, parsed or that names another key is ignored.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "finhil/controller/certificate_store.hpp"

namespace finhil::certificate_cache {

/// $FINHIL_CACHE_DIR, $XDG_CACHE_HOME/finhil or $HOME/.cache/finhil (the first that is set and not empty).
[[nodiscard]] std::optional<std::filesystem::path> default_dir();
/// FINHIL_NO_CACHE set to anything but "" or "0".
[[nodiscard]] bool disabled_by_env();
/// finhil's version and git revision; with a dirty or unknown revision also the running executable's size and
/// modification time (any rebuild is a new identity).
[[nodiscard]] std::string build_identity();

class FileCertificateStore final : public controller::CertificateStore {
 public:
  FileCertificateStore(std::filesystem::path dir, std::string build);
  [[nodiscard]] std::optional<std::string> load(const std::string& key) override;
  void save(const std::string& key, const std::string& text) override;
  [[nodiscard]] const std::filesystem::path& dir() const noexcept { return dir_; }
  /// The file an entry for `key` lives in.
  [[nodiscard]] std::filesystem::path file_for(const std::string& key) const;

 private:
  std::filesystem::path dir_;
  std::string build_;
};

/// The store this process uses: null when `no_cache`, FINHIL_NO_CACHE or no directory is known.
[[nodiscard]] std::unique_ptr<FileCertificateStore> open_default(bool no_cache);

}  // namespace finhil::certificate_cache
