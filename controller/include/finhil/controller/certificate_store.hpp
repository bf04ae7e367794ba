#pragma once
// A store of proved certificates that outlives the process (docs/controllers.md, "Certificate cache"). The
// controller library only defines the interface and what it stores: make_design looks a proof up by a key of
// its exact inputs and, on a hit, re-checks the stored set before using it. The file-backed store (I/O) is
// finhil::certificate_cache (controller/cache/).
#include <optional>
#include <string>

namespace finhil::controller {

class CertificateStore {
 public:
  virtual ~CertificateStore() = default;
  /// The text stored under `key`, or nullopt (absent, unreadable, corrupt or written for another key/version).
  [[nodiscard]] virtual std::optional<std::string> load(const std::string& key) = 0;
  /// Stores `text` under `key`; a store that cannot write drops it silently (the cache is an optimisation).
  virtual void save(const std::string& key, const std::string& text) = 0;
};

}  // namespace finhil::controller
