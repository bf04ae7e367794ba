#pragma once
// finhil::controller plugin loader (docs/controller-plugins.md): a shared library speaking the C ABI of
// plugin_abi.h, wrapped as the Controller interface. Setup (load_plugin) does I/O (dlopen) and throws
// PluginError naming the file and what is wrong; update() is real-time (no allocation, no exceptions).
//
//   auto ctl = load_plugin(params, card, card_yaml, 1e-3, reference);   // params hold library=PATH
//   ctl->reset(theta_m0);
//   Command c = ctl->update(measurement, ref.motor(t));                  // real-time
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "finhil/controller/controller.hpp"
#include "finhil/controller/plugin_abi.h"
#include "finhil/controller/reference.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::controller {

/// The controller name a plan gives to select a plugin (params: library=PATH + the plugin's own).
inline constexpr const char* kPluginControllerName = "plugin";
/// The parameter naming the shared library (absolute, or relative to the working directory).
inline constexpr const char* kPluginLibraryParam = "library";

/// Raised at setup: missing file, not a shared library, no entry symbol ("not a finhil plugin"), ABI
/// version mismatch, missing function pointer, create() failing (its message). Never in the cycle.
class PluginError : public DesignError {
 public:
  using DesignError::DesignError;
};

/// An opened plugin library (dlopen handle + the table). Closed when the last user goes away.
class PluginLibrary;

/// A plugin as a Controller. The Design it carries has controller = "plugin", the control period, the
/// plant coefficients and uses_tachometer from create(); certificate kind none (the declared certificate,
/// if any, is in declared_certificate()).
class PluginController final : public Controller {
 public:
  PluginController(std::shared_ptr<PluginLibrary> lib, void* handle, const finhil_plugin_info& info, Design d,
                   std::string library_path);
  ~PluginController() override;

  [[nodiscard]] Command update(const Measurement& m, const RefSample& ref) noexcept override;  // real-time
  void reset(double theta_m0 = 0.0, double omega_m0 = 0.0) noexcept override;

  [[nodiscard]] const std::string& plugin_name() const noexcept { return plugin_name_; }
  [[nodiscard]] const std::string& library_path() const noexcept { return library_path_; }
  [[nodiscard]] bool reports_rho() const noexcept { return info_.reports_rho != 0; }
  /// The certificate the plugin declares (nullopt: it exports none).
  [[nodiscard]] const std::optional<finhil_certificate>& declared_certificate() const noexcept { return cert_; }
  /// Cycles in which update() returned a negative code (0 V was commanded instead) or a non-finite command.
  [[nodiscard]] std::uint64_t error_cycles() const noexcept { return error_cycles_; }

 private:
  friend std::unique_ptr<PluginController> load_plugin(const ParamMap&, const plant::PlantParams&, const std::string&,
                                                       double, const std::optional<Reference>&);
  std::shared_ptr<PluginLibrary> lib_;
  const finhil_plugin_table* table_;
  void* handle_;
  finhil_plugin_info info_;
  std::string plugin_name_, library_path_;
  std::optional<finhil_certificate> cert_;
  std::uint64_t error_cycles_ = 0;
};

/// Open the plugin named by params["library"], check it (entry symbol, ABI version, function pointers) and
/// create one controller. The other params go to create() unchanged. `plant_card_yaml` may be empty.
/// Throws PluginError (file and reason) or DesignError (no library parameter).
[[nodiscard]] std::unique_ptr<PluginController> load_plugin(const ParamMap& params, const plant::PlantParams& plant,
                                                            const std::string& plant_card_yaml, double control_period,
                                                            const std::optional<Reference>& reference = std::nullopt);

/// What opening a plugin library (without create) tells: its table's name and whether it can declare a
/// certificate at all (a table without the certificate function never does).
struct PluginLibraryInfo {
  std::string name;
  bool exports_certificate = false;
};
/// Only open and check the library (no create): throws PluginError like load_plugin.
[[nodiscard]] PluginLibraryInfo check_plugin_library(const std::string& path);

/// design.json for a plugin run: controller "plugin", "kind": "plugin", the plugin's name and library, the
/// params, the plant coefficients, uses_tachometer, and the certificate: the declared one as a
/// sampled_ellipsoid with "origin": "declared" (scored like a derived one), or {"kind": "none"}.
[[nodiscard]] std::string plugin_design_json(const PluginController& c, int indent = 2);

}  // namespace finhil::controller
