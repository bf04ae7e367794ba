// finhil_can_rogue — a second sender on a run's CAN bus, for the bus-integrity tests (integrity_e2e.sh).
//   finhil_can_rogue URI MODE DURATION_S
// MODE  amp10      after every 20th AMP_CMD of the controller, one of its own: the next counter (as read from the
//                  controller's frame), the same tick, Amp_Enable = 1 and +10 V — a correctly protected frame
//       offset     the same after every AMP_CMD, with the controller's voltage + 0.3 V
//       duplicate  every 50th POT frame sent again, byte for byte
// Prints "ROGUE ready" once listening and "ROGUE injected N" at the end. Test helper: not installed.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/codec.hpp"

namespace hio = finhil::hil_io;

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: finhil_can_rogue URI amp10|offset|duplicate DURATION_S\n");
    return 2;
  }
  const std::string uri = argv[1], mode = argv[2];
  const double duration = std::strtod(argv[3], nullptr);
  if (mode != "amp10" && mode != "offset" && mode != "duplicate") {
    std::fprintf(stderr, "finhil_can_rogue: unknown mode '%s'\n", mode.c_str());
    return 2;
  }
  try {
    auto bus = hio::make_bus(uri);
    std::atomic<std::uint64_t> injected{0}, seen{0};
    hio::Bus* out = bus.get();
    bus->set_receive_callback([&](const hio::CanFrame& f) {
      if (mode == "duplicate") {
        if (f.id == hio::can_id::kPotentiometer && ++seen % 50 == 0 && out->send(f) == hio::SendResult::kOk)
          ++injected;
        return;
      }
      if (f.id != hio::can_id::kAmplifierCommand) return;
      hio::AmplifierCommand a;
      if (hio::decode(f, a) != hio::DecodeStatus::kOk) return;  // our own (looped back) frames decode too
      if (mode == "amp10" && ++seen % 20 != 0) return;
      a.counter = static_cast<std::uint8_t>((a.counter + 1) % 15);
      a.enable = true;
      a.u_c_V = mode == "amp10" ? 10.0 : a.u_c_V + 0.3;
      hio::CanFrame r;
      if (hio::encode(a, r) == hio::EncodeStatus::kOk && out->send(r) == hio::SendResult::kOk) ++injected;
    });
    bus->open();
    std::printf("ROGUE ready\n");
    std::fflush(stdout);
    std::this_thread::sleep_for(std::chrono::duration<double>(duration));
    bus->close();
    std::printf("ROGUE injected %llu\n", static_cast<unsigned long long>(injected.load()));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "finhil_can_rogue: %s\n", e.what());
    return 2;
  }
}
