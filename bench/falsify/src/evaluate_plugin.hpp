#pragma once
// finhil::falsify — controllers the bench did not design (docs/falsify.md "Controllers the bench did
// not design"). Private to the library.
//  * Plugins in process: a pool of PluginController instances per design key. create() calls are serialised under
//    the pool's mutex (setup, never in the cycle); an evaluation leases one instance for its whole run, so two
//    worker threads never share one, and returns it afterwards (reset() at the run's start puts it at rest).
//  * Declared certificates (a plugin's certificate export, an external profile's `certificate:` block): mapped
//    onto the Design's sampled certificate fields, so the in-process loop scores them exactly as a derived one
//    (margin 1 − sup √(V/c), t ≥ settle time — the reporter's stability.margin).
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"
#include "finhil/controller/controller.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/controller/plugin.hpp"

namespace finhil::falsify {

/// Owns nothing (a pooled plugin instance, returned on destruction) or a built-in controller.
class ControllerLease {
 public:
  explicit ControllerLease(std::unique_ptr<controller::Controller> own) : own_(std::move(own)), ctl_(own_.get()) {}
  ControllerLease(class PluginPool* pool, std::string key, std::unique_ptr<controller::PluginController> p);
  ControllerLease(const ControllerLease&) = delete;
  ControllerLease& operator=(const ControllerLease&) = delete;
  ~ControllerLease();
  controller::Controller* operator->() const noexcept { return ctl_; }

 private:
  std::unique_ptr<controller::Controller> own_;
  class PluginPool* pool_ = nullptr;
  std::string key_;
  std::unique_ptr<controller::PluginController> plugin_;
  controller::Controller* ctl_ = nullptr;
};

class PluginPool {
 public:
  /// The design of the plugin run (created once per key; the instance is kept for the first lease), with a
  /// declared certificate mapped onto the sampled certificate fields. Throws PluginError / DesignError.
  /// `params`, `ref`: the run's controller params and reference (as for a built-in design); the plant is the
  /// card's nominal values (plan.plant_card_yaml, no overrides), as finhil-controller gives it.
  [[nodiscard]] controller::Design design(const bench::RunSpec& run, const std::string& key,
                                          const controller::ParamMap& params, const controller::Reference& ref);
  /// A free instance for `key` (a key design() saw; created under the mutex when none is free).
  [[nodiscard]] ControllerLease acquire(const std::string& key);
  void give_back(const std::string& key, std::unique_ptr<controller::PluginController> p);

 private:
  /// What create() is given for one design key (the run's card text, period, params, reference).
  struct Recipe {
    std::string card_yaml, card_path;
    double period = 0.0;
    controller::ParamMap params;
    controller::Reference ref;
  };
  [[nodiscard]] static std::unique_ptr<controller::PluginController> create(const Recipe& r);
  std::mutex mu_;
  std::map<std::string, Recipe> recipes_;
  std::map<std::string, std::vector<std::unique_ptr<controller::PluginController>>> free_;
};

/// Map a declared certificate (design.json form: kind sampled_ellipsoid, M, c, assumptions) onto `d`:
/// certificate kSampledEllipsoid, ellipse M / c / bound, quantisation (+inf when not stated: the reporter cannot
/// check the noise either), noise bound (0 when not stated), saturation_free. `d.certificate_note` says
/// "declared, not derived". Returns false (d unchanged) for kind none / no certificate.
bool apply_declared_certificate(const nlohmann::json& cert, controller::Design& d);

/// The Design of an external controller's run (nothing runs in process): gear and u_c_max of the card, the
/// profile's declared certificate. Throws on a bad card.
[[nodiscard]] controller::Design external_design(const bench::RunSpec& run);

}  // namespace finhil::falsify
