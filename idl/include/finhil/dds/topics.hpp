#pragma once
// finhil's DDS topic names and the type each topic carries. QoS per topic: config/dds/*.xml, whose
// data_writer / data_reader profiles are named exactly like the topic (docs/dds-qos.md has the table).

#include <string_view>

#include <finhil/msg/finhil.h>
#include <finhil/msg/finhilPubSubTypes.h>

namespace finhil::dds {

inline constexpr std::string_view kTopicPlan = "finhil/plan";                  // msg::Plan
inline constexpr std::string_view kTopicRunControl = "finhil/run_control";     // msg::RunControl
inline constexpr std::string_view kTopicTruth = "finhil/truth";                // msg::TruthBatch
inline constexpr std::string_view kTopicTelemetry = "finhil/telemetry";        // msg::TelemetryBatch
inline constexpr std::string_view kTopicDesign = "finhil/design";              // msg::Design
inline constexpr std::string_view kTopicStatus = "finhil/status";              // msg::NodeStatus
inline constexpr std::string_view kTopicResult = "finhil/result";              // msg::RunResult
inline constexpr std::string_view kTopicLoadCommand = "finhil/load_command";   // msg::LoadCommand

// The participant profile every profile file must define (localhost.xml, lan.xml).
inline constexpr std::string_view kParticipantProfile = "finhil_participant";

// Topic of each finhil type: Writer<T> / Reader<T> use it when no topic name is given.
template <class T>
struct TopicTraits;  // undefined for non-topic types

#define FINHIL_DDS_TOPIC(Type, Name)                  \
  template <>                                         \
  struct TopicTraits<msg::Type> {                     \
    using PubSubType = msg::Type##PubSubType;         \
    static constexpr std::string_view name = Name;    \
  }
FINHIL_DDS_TOPIC(Plan, kTopicPlan);
FINHIL_DDS_TOPIC(RunControl, kTopicRunControl);
FINHIL_DDS_TOPIC(TruthBatch, kTopicTruth);
FINHIL_DDS_TOPIC(TelemetryBatch, kTopicTelemetry);
FINHIL_DDS_TOPIC(Design, kTopicDesign);
FINHIL_DDS_TOPIC(NodeStatus, kTopicStatus);
FINHIL_DDS_TOPIC(RunResult, kTopicResult);
FINHIL_DDS_TOPIC(LoadCommand, kTopicLoadCommand);
#undef FINHIL_DDS_TOPIC

// Every topic name, in a stable order (for tools and tests).
inline constexpr std::string_view kAllTopics[] = {kTopicPlan,   kTopicRunControl, kTopicTruth,
                                                   kTopicTelemetry, kTopicDesign, kTopicStatus,
                                                   kTopicResult, kTopicLoadCommand};

}  // namespace finhil::dds
