#pragma once
// The one pair of converters between finhil's reference (controller::Reference — also bench::Reference) and the
// plan's wire form (IDL msg::ReferenceDef): the bench writes plans with reference_to_def, the nodes (the
// controller evaluates it, the plant sends FIN_CMD from it) and the bench read them with reference_from_plan.
// Header-only: it needs finhil::controller's reference.hpp, which every includer links.
#include <stdexcept>
#include <string>

#include <finhil/controller/reference.hpp>
#include <finhil/msg/finhil.h>

namespace finhil::dds {

/// Throws std::invalid_argument naming plan.reference.kind / .axis for a value the generator does not know.
inline controller::Reference reference_from_plan(const msg::ReferenceDef& r) {
  namespace ctl = finhil::controller;
  ctl::Reference o;
  switch (r.kind()) {
    case msg::REF_CONSTANT: o.kind = ctl::RefKind::kConstant; break;
    case msg::REF_SINE: o.kind = ctl::RefKind::kSine; break;
    case msg::REF_STEP: o.kind = ctl::RefKind::kStep; break;
    case msg::REF_CHIRP: o.kind = ctl::RefKind::kChirp; break;
    case msg::REF_SQUARE: o.kind = ctl::RefKind::kSquare; break;
    case msg::REF_TRAPEZOID: o.kind = ctl::RefKind::kTrapezoid; break;
    case msg::REF_TABLE: o.kind = ctl::RefKind::kTable; break;
    default: throw std::invalid_argument("plan.reference.kind: unknown value " + std::to_string(r.kind()));
  }
  if (r.axis() != msg::AXIS_FIN && r.axis() != msg::AXIS_MOTOR)
    throw std::invalid_argument("plan.reference.axis: unknown value " + std::to_string(r.axis()));
  o.axis = r.axis() == msg::AXIS_FIN ? ctl::RefAxis::kFin : ctl::RefAxis::kMotor;
  o.amplitude_rad = r.amplitude_rad();
  o.offset_rad = r.offset_rad();
  o.frequency_hz = r.frequency_hz();
  o.frequency_end_hz = r.frequency_end_hz();
  o.phase_rad = r.phase_rad();
  o.t_start_s = r.t_start_s();
  o.ramp_s = r.ramp_s();
  o.hold_s = r.hold_s();
  o.sweep_s = r.sweep_s();
  o.table_t_s = r.table_t_s();
  o.table_value_rad = r.table_value_rad();
  return o;
}

/// The wire form of a reference (every field, the table included).
inline msg::ReferenceDef reference_to_def(const controller::Reference& r) {
  namespace ctl = finhil::controller;
  msg::ReferenceDef d;
  switch (r.kind) {
    case ctl::RefKind::kConstant: d.kind(msg::REF_CONSTANT); break;
    case ctl::RefKind::kSine: d.kind(msg::REF_SINE); break;
    case ctl::RefKind::kStep: d.kind(msg::REF_STEP); break;
    case ctl::RefKind::kChirp: d.kind(msg::REF_CHIRP); break;
    case ctl::RefKind::kSquare: d.kind(msg::REF_SQUARE); break;
    case ctl::RefKind::kTrapezoid: d.kind(msg::REF_TRAPEZOID); break;
    case ctl::RefKind::kTable: d.kind(msg::REF_TABLE); break;
  }
  d.axis(r.axis == ctl::RefAxis::kFin ? msg::AXIS_FIN : msg::AXIS_MOTOR);
  d.amplitude_rad(r.amplitude_rad);
  d.offset_rad(r.offset_rad);
  d.frequency_hz(r.frequency_hz);
  d.frequency_end_hz(r.frequency_end_hz);
  d.phase_rad(r.phase_rad);
  d.t_start_s(r.t_start_s);
  d.ramp_s(r.ramp_s);
  d.hold_s(r.hold_s);
  d.sweep_s(r.sweep_s);
  d.table_t_s(r.table_t_s);
  d.table_value_rad(r.table_value_rad);
  return d;
}

}  // namespace finhil::dds
