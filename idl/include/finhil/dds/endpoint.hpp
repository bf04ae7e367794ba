#pragma once
// finhil::dds::Writer<T> / Reader<T> — typed DDS endpoints on a finhil topic, QoS from the XML profile named
// like the topic (config/dds/*.xml). RAII: the DDS entities die with the object (before its Participant).
//
// THREADING: every hook and the Reader's on_data callback run on a Fast DDS listener thread, NOT in a
// real-time context: never call them from, or block in them on, a control cycle. Hooks must not destroy
// their own Writer/Reader. write() takes DDS locks and may allocate: call it from a non-real-time thread
// (nodes hand samples to such a thread through a lock-free queue).
// A Reader constructed with on_data delivers samples already available (transient-local history) once from
// inside its constructor, on the constructing thread; later samples arrive on the DDS thread.
// Declare Writers/Readers AFTER their Participant (they must be destroyed first).

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <finhil/dds/participant.hpp>
#include <finhil/dds/topics.hpp>

namespace finhil::dds {

// Plain copies of the DDS statuses a finhil node cares about.
struct MatchedStatus {
  std::int32_t current_count = 0;         // matched remote endpoints now
  std::int32_t current_count_change = 0;  // since the last callback
  std::int32_t total_count = 0;
};
struct LivelinessStatus {  // reader side: writers alive / lost their lease
  std::int32_t alive_count = 0;
  std::int32_t not_alive_count = 0;
  std::int32_t alive_count_change = 0;
  std::int32_t not_alive_count_change = 0;
};
struct DeadlineStatus {  // requested (reader) or offered (writer) deadline missed
  std::uint32_t total_count = 0;
  std::int32_t total_count_change = 0;
};
struct SampleMeta {
  std::int64_t source_timestamp_ns = 0;  // writer's clock (CLOCK_REALTIME) at write
};

struct WriterHooks {  // all optional; called on a DDS thread
  std::function<void(const MatchedStatus&)> on_publication_matched;
  std::function<void(const DeadlineStatus&)> on_offered_deadline_missed;
  std::function<void(std::uint32_t total_count)> on_liveliness_lost;
};

namespace detail {
class WriterCore {
 public:
  WriterCore(Participant& participant, std::string_view topic,
             eprosima::fastdds::dds::TopicDataType* (*make_type)(), WriterHooks hooks);
  ~WriterCore();
  WriterCore(const WriterCore&) = delete;
  WriterCore& operator=(const WriterCore&) = delete;
  bool write(const void* sample);
  bool dispose(const void* sample);
  bool unregister(const void* sample);
  int matched() const;
  bool wait_for_matched(int count, std::chrono::milliseconds timeout) const;
  bool wait_for_acknowledgments(std::chrono::milliseconds timeout);
  const std::string& topic() const { return topic_; }

 private:
  struct Impl;
  std::string topic_;
  std::unique_ptr<Impl> impl_;
};

class ReaderCore {
 public:
  struct Hooks {
    std::function<void()> on_data_available;  // set by Reader<T> when an on_data callback is given
    std::function<void(const MatchedStatus&)> on_subscription_matched;
    std::function<void(const LivelinessStatus&)> on_liveliness_changed;
    std::function<void(const DeadlineStatus&)> on_requested_deadline_missed;
    std::function<void(std::int32_t total_count)> on_sample_lost;
    double liveliness_lease_s = 0.0;  // > 0: requested liveliness lease (AUTOMATIC) instead of the profile's
  };
  ReaderCore(Participant& participant, std::string_view topic,
             eprosima::fastdds::dds::TopicDataType* (*make_type)(), Hooks hooks);
  ~ReaderCore();
  ReaderCore(const ReaderCore&) = delete;
  ReaderCore& operator=(const ReaderCore&) = delete;
  // Takes the next valid sample into *sample (skips dispose/unregister notices). False: none left.
  bool take_next(void* sample, SampleMeta* meta);
  int matched() const;
  bool wait_for_matched(int count, std::chrono::milliseconds timeout) const;
  bool wait_for_data(std::chrono::milliseconds timeout);
  const std::string& topic() const { return topic_; }

 private:
  struct Impl;
  std::string topic_;
  std::unique_ptr<Impl> impl_;
};

// run_id is an unbounded string (it holds a scenario name, up to 100 bytes, so it could never fit the 16-byte
// key hash), but fastddsgen's key buffer holds 255 characters. node_name is string<11> in idl/finhil.idl: its
// key serialises to ≤ 16 bytes, the key hash is then the key itself (readable by a second vendor's DDS).
inline constexpr std::size_t kMaxRunIdLength = 255;
inline constexpr std::size_t kMaxNodeNameLength = 11;
// bench_id ("<host>:<pid>:<session hex>"), capped so that a status with an intruder's id stays small.
inline constexpr std::size_t kMaxBenchIdLength = 64;
template <class T>
bool key_fits(const T& sample) {
  if constexpr (requires { sample.run_id(); }) {
    if (sample.run_id().size() > kMaxRunIdLength) return false;
  }
  if constexpr (requires { sample.node_name(); }) {
    if (sample.node_name().size() > kMaxNodeNameLength) return false;
  }
  if constexpr (requires { sample.bench_id(); }) {
    if (sample.bench_id().size() > kMaxBenchIdLength) return false;
  }
  return true;
}
}  // namespace detail

template <class T, class PubSubT = typename TopicTraits<T>::PubSubType>
class Writer {
 public:
  // On the topic of T (TopicTraits<T>::name), or on an explicit topic name. QoS: the data_writer profile
  // named like the topic; throws std::runtime_error naming the profile file and topic if it is missing.
  explicit Writer(Participant& participant, WriterHooks hooks = {})
      : Writer(participant, TopicTraits<T>::name, std::move(hooks)) {}
  Writer(Participant& participant, std::string_view topic, WriterHooks hooks = {})
      : core_(participant, topic, &make_type, std::move(hooks)) {}

  // Publishes one sample; false when DDS refused it (or a bounded string exceeds its IDL bound).
  bool write(const T& sample) { return detail::key_fits(sample) && core_.write(&sample); }
  // Disposes / unregisters the instance with the key of `sample` (e.g. the bench after a run, so that
  // late joiners no longer get that run's transient-local plan).
  bool dispose(const T& sample) { return detail::key_fits(sample) && core_.dispose(&sample); }
  bool unregister(const T& sample) { return detail::key_fits(sample) && core_.unregister(&sample); }
  // Matched readers now; wait (polling, 10 ms) until at least `count` are matched.
  int matched() const { return core_.matched(); }
  bool wait_for_matched(int count, std::chrono::milliseconds timeout) const {
    return core_.wait_for_matched(count, timeout);
  }
  // Reliable topics: wait until every matched reader acknowledged everything written (before exiting).
  bool wait_for_acknowledgments(std::chrono::milliseconds timeout) {
    return core_.wait_for_acknowledgments(timeout);
  }
  const std::string& topic() const { return core_.topic(); }

 private:
  static eprosima::fastdds::dds::TopicDataType* make_type() { return new PubSubT(); }
  detail::WriterCore core_;
};

template <class T>
struct ReaderHooks {  // all optional; called on a DDS thread
  // Each received sample. When set, the reader takes samples itself: do not also call take_all().
  std::function<void(const T&, const SampleMeta&)> on_data;
  std::function<void(const MatchedStatus&)> on_subscription_matched;
  std::function<void(const LivelinessStatus&)> on_liveliness_changed;
  std::function<void(const DeadlineStatus&)> on_requested_deadline_missed;
  std::function<void(std::int32_t total_count)> on_sample_lost;
  // > 0: the reader requests this AUTOMATIC liveliness lease [s] (≥ the writers' offered one, else no match), so
  // that on_liveliness_changed reports a writer that died; 0: the profile's (often infinite: never reported).
  double liveliness_lease_s = 0.0;
};

template <class T, class PubSubT = typename TopicTraits<T>::PubSubType>
class Reader {
 public:
  explicit Reader(Participant& participant, ReaderHooks<T> hooks = {})
      : Reader(participant, TopicTraits<T>::name, std::move(hooks)) {}
  Reader(Participant& participant, std::string_view topic, ReaderHooks<T> hooks = {})
      : core_(participant, topic, &make_type, core_hooks(std::move(hooks))) {}

  // Every valid sample received and not yet taken (empty when an on_data callback consumes them).
  std::vector<T> take_all() {
    std::vector<T> out;
    T sample;
    while (core_.take_next(&sample, nullptr)) out.push_back(std::move(sample));
    return out;
  }
  // Blocks until unread data is available or the timeout passes (true: data available).
  bool wait_for_data(std::chrono::milliseconds timeout) { return core_.wait_for_data(timeout); }
  int matched() const { return core_.matched(); }
  bool wait_for_matched(int count, std::chrono::milliseconds timeout) const {
    return core_.wait_for_matched(count, timeout);
  }
  const std::string& topic() const { return core_.topic(); }

 private:
  static eprosima::fastdds::dds::TopicDataType* make_type() { return new PubSubT(); }
  detail::ReaderCore::Hooks core_hooks(ReaderHooks<T> h) {
    detail::ReaderCore::Hooks c;
    if (h.on_data) {
      c.on_data_available = [this, cb = std::move(h.on_data)]() {
        T sample;
        SampleMeta meta;
        while (core_.take_next(&sample, &meta)) cb(sample, meta);
      };
    }
    c.on_subscription_matched = std::move(h.on_subscription_matched);
    c.on_liveliness_changed = std::move(h.on_liveliness_changed);
    c.on_requested_deadline_missed = std::move(h.on_requested_deadline_missed);
    c.on_sample_lost = std::move(h.on_sample_lost);
    c.liveliness_lease_s = h.liveliness_lease_s;
    return c;
  }
  detail::ReaderCore core_;
};

// Convenience aliases for finhil's topics.
using PlanWriter = Writer<msg::Plan>;
using PlanReader = Reader<msg::Plan>;
using RunControlWriter = Writer<msg::RunControl>;
using RunControlReader = Reader<msg::RunControl>;
using TruthWriter = Writer<msg::TruthBatch>;
using TruthReader = Reader<msg::TruthBatch>;
using TelemetryWriter = Writer<msg::TelemetryBatch>;
using TelemetryReader = Reader<msg::TelemetryBatch>;
using DesignWriter = Writer<msg::Design>;
using DesignReader = Reader<msg::Design>;
using StatusWriter = Writer<msg::NodeStatus>;
using StatusReader = Reader<msg::NodeStatus>;
using ResultWriter = Writer<msg::RunResult>;
using ResultReader = Reader<msg::RunResult>;
using LoadCommandWriter = Writer<msg::LoadCommand>;
using LoadCommandReader = Reader<msg::LoadCommand>;

}  // namespace finhil::dds
