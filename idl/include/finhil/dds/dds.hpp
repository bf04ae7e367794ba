#pragma once
// finhil::dds umbrella header: generated types (finhil::msg::*), topic names, Participant, Writer/Reader.
#include <finhil/dds/endpoint.hpp>
#include <finhil/dds/participant.hpp>
#include <finhil/dds/topics.hpp>
