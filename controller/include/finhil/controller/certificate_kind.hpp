#pragma once
// The kind of a controller's practical-stability certificate — the one definition the designs, design.json's
// writer and the reporter share (docs/certificate.md).
#include <cstdint>

namespace finhil::controller {

/// kSampledEllipsoid: an invariant ellipse of the sampled loop that runs (docs/certificate.md); kNone: no
/// certificate (the PID, or a design for which no sampled-data proof is built) — never a vacuous one.
enum class CertificateKind : std::uint8_t { kNone, kSampledEllipsoid };

/// "none" | "sampled_ellipsoid" (design.json's certificate.kind).
[[nodiscard]] const char* to_string(CertificateKind k) noexcept;

}  // namespace finhil::controller
