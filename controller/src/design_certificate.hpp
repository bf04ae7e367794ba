#pragma once
// Private to finhil_controller: the sampled-data certificate of robust_observer and robust_output (augmented
// loops, certificate_loops.hpp) with its uncertainty terms from the card, the reference and the sensors, and the
// refusals (docs/certificate.md). Not installed.
#include "design_internal.hpp"

namespace finhil::controller::detail {

/// Proves (or refuses, via P.fail naming the parameter and value) the augmented certificate of d (observer or
/// output), and the 3-state (inductance) bound next to it. require_certificate=0 declines instead of refusing.
/// `store` (may be null): the cross-process cache of the 2-state proofs (d.certificate_cache says hit|miss|off).
void augmented_certificate(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                           const std::string& tuning_key, const std::string& tuning_value, CertificateStore* store);

}  // namespace finhil::controller::detail
