// finhil::hil_io — library anchor (version string).
namespace finhil::hil_io {
const char* version() noexcept { return "0.1.0"; }
}  // namespace finhil::hil_io
