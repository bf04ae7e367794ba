#pragma once
// finhil::hil_io::rt — umbrella header of the real-time runtime (see docs/realtime.md).
#include "finhil/hil_io/rt/clock.hpp"
#include "finhil/hil_io/rt/histogram.hpp"
#include "finhil/hil_io/rt/periodic_loop.hpp"
#include "finhil/hil_io/rt/process.hpp"
#include "finhil/hil_io/rt/publisher.hpp"
#include "finhil/hil_io/rt/realtime_setup.hpp"
#include "finhil/hil_io/rt/spsc_ring.hpp"
#include "finhil/hil_io/rt/watchdog.hpp"
