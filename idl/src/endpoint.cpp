// Type-erased DataWriter / DataReader with listener hooks (the typed Writer<T>/Reader<T> wrap these).
#include <finhil/dds/endpoint.hpp>

#include <stdexcept>
#include <thread>

#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>

namespace fdds = eprosima::fastdds::dds;

namespace finhil::dds::detail {
namespace {
eprosima::fastrtps::Duration_t to_duration(std::chrono::milliseconds ms) {
  const auto count = ms.count() < 0 ? 0 : ms.count();
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(count / 1000),
                          static_cast<std::uint32_t>((count % 1000) * 1000000));
}

template <class Pred>
bool poll_until(Pred pred, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}
}  // namespace

// ---------------------------------------------------------------- writer
struct WriterCore::Impl : public fdds::DataWriterListener {
  WriterHooks hooks;
  fdds::Publisher* publisher = nullptr;
  fdds::DataWriter* writer = nullptr;

  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    if (hooks.on_publication_matched) {
      hooks.on_publication_matched({s.current_count, s.current_count_change, s.total_count});
    }
  }
  void on_offered_deadline_missed(fdds::DataWriter*, const fdds::OfferedDeadlineMissedStatus& s) override {
    if (hooks.on_offered_deadline_missed) {
      hooks.on_offered_deadline_missed({static_cast<std::uint32_t>(s.total_count), static_cast<std::int32_t>(s.total_count_change)});
    }
  }
  void on_liveliness_lost(fdds::DataWriter*, const fdds::LivelinessLostStatus& s) override {
    if (hooks.on_liveliness_lost) hooks.on_liveliness_lost(static_cast<std::uint32_t>(s.total_count));
  }
};

WriterCore::WriterCore(Participant& participant, std::string_view topic, fdds::TopicDataType* (*make_type)(),
                       WriterHooks hooks)
    : topic_(topic), impl_(std::make_unique<Impl>()) {
  impl_->hooks = std::move(hooks);
  impl_->publisher = participant.publisher();
  fdds::Topic* t = participant.topic(topic, make_type);
  fdds::DataWriterQos qos;
  if (impl_->publisher->get_datawriter_qos_from_profile(topic_, qos) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("finhil::dds: DDS profile file " + participant.profile_file() +
                             " has no data_writer profile \"" + topic_ + "\"");
  }
  impl_->writer = impl_->publisher->create_datawriter(t, qos, impl_.get(), fdds::StatusMask::all());
  if (impl_->writer == nullptr) {
    if (participant.secure())
      throw std::runtime_error("finhil::dds: cannot create a writer on " + topic_ + ": not permitted to publish it " +
                               "by the permissions of security role '" + participant.security_role() +
                               "' (or inconsistent QoS in " + participant.profile_file() + ")");
    throw std::runtime_error("finhil::dds: cannot create a writer on " + topic_ +
                             " (inconsistent QoS in data_writer profile \"" + topic_ + "\" of " +
                             participant.profile_file() + "?)");
  }
}

WriterCore::~WriterCore() {
  if (impl_->writer != nullptr) {
    impl_->writer->set_listener(nullptr);
    impl_->publisher->delete_datawriter(impl_->writer);
  }
}

bool WriterCore::write(const void* sample) {
  try {
    return impl_->writer->write(const_cast<void*>(sample));
  } catch (const std::exception&) {  // fastcdr throws when a buffer cannot hold the sample
    return false;
  }
}

bool WriterCore::dispose(const void* sample) {
  try {
    return impl_->writer->dispose(const_cast<void*>(sample), fdds::HANDLE_NIL) == ReturnCode_t::RETCODE_OK;
  } catch (const std::exception&) {
    return false;
  }
}

bool WriterCore::unregister(const void* sample) {
  try {
    return impl_->writer->unregister_instance(const_cast<void*>(sample), fdds::HANDLE_NIL) ==
           ReturnCode_t::RETCODE_OK;
  } catch (const std::exception&) {
    return false;
  }
}

int WriterCore::matched() const {
  fdds::PublicationMatchedStatus s;
  impl_->writer->get_publication_matched_status(s);
  return s.current_count;
}

bool WriterCore::wait_for_matched(int count, std::chrono::milliseconds timeout) const {
  return poll_until([&] { return matched() >= count; }, timeout);
}

bool WriterCore::wait_for_acknowledgments(std::chrono::milliseconds timeout) {
  return impl_->writer->wait_for_acknowledgments(to_duration(timeout)) == ReturnCode_t::RETCODE_OK;
}

// ---------------------------------------------------------------- reader
struct ReaderCore::Impl : public fdds::DataReaderListener {
  Hooks hooks;
  fdds::Subscriber* subscriber = nullptr;
  fdds::DataReader* reader = nullptr;

  void on_data_available(fdds::DataReader*) override {
    if (hooks.on_data_available) hooks.on_data_available();
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
    if (hooks.on_subscription_matched) {
      hooks.on_subscription_matched({s.current_count, s.current_count_change, s.total_count});
    }
  }
  void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override {
    if (hooks.on_liveliness_changed) {
      hooks.on_liveliness_changed(
          {s.alive_count, s.not_alive_count, s.alive_count_change, s.not_alive_count_change});
    }
  }
  void on_requested_deadline_missed(fdds::DataReader*, const fdds::RequestedDeadlineMissedStatus& s) override {
    if (hooks.on_requested_deadline_missed) {
      hooks.on_requested_deadline_missed({static_cast<std::uint32_t>(s.total_count), static_cast<std::int32_t>(s.total_count_change)});
    }
  }
  void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& s) override {
    if (hooks.on_sample_lost) hooks.on_sample_lost(s.total_count);
  }
};

ReaderCore::ReaderCore(Participant& participant, std::string_view topic, fdds::TopicDataType* (*make_type)(),
                       Hooks hooks)
    : topic_(topic), impl_(std::make_unique<Impl>()) {
  impl_->hooks = std::move(hooks);
  impl_->subscriber = participant.subscriber();
  fdds::Topic* t = participant.topic(topic, make_type);
  fdds::DataReaderQos qos;
  if (impl_->subscriber->get_datareader_qos_from_profile(topic_, qos) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("finhil::dds: DDS profile file " + participant.profile_file() +
                             " has no data_reader profile \"" + topic_ + "\"");
  }
  if (impl_->hooks.liveliness_lease_s > 0.0) {
    qos.liveliness().kind = fdds::AUTOMATIC_LIVELINESS_QOS;
    qos.liveliness().lease_duration = eprosima::fastrtps::Duration_t(impl_->hooks.liveliness_lease_s);
  }
  // Created without listener, attached once impl_->reader is set (a callback may take() at once).
  impl_->reader = impl_->subscriber->create_datareader(t, qos, nullptr, fdds::StatusMask::none());
  if (impl_->reader == nullptr) {
    if (participant.secure())
      throw std::runtime_error("finhil::dds: cannot create a reader on " + topic_ + ": not permitted to subscribe " +
                               "to it by the permissions of security role '" + participant.security_role() +
                               "' (or inconsistent QoS in " + participant.profile_file() + ")");
    throw std::runtime_error("finhil::dds: cannot create a reader on " + topic_ +
                             " (inconsistent QoS in data_reader profile \"" + topic_ + "\" of " +
                             participant.profile_file() + "?)");
  }
  impl_->reader->set_listener(impl_.get(), fdds::StatusMask::all());
  // Samples that arrived before the listener was attached (transient-local history) are delivered now.
  if (impl_->hooks.on_data_available) impl_->hooks.on_data_available();
}

ReaderCore::~ReaderCore() {
  if (impl_->reader != nullptr) {
    impl_->reader->set_listener(nullptr);
    impl_->subscriber->delete_datareader(impl_->reader);
  }
}

bool ReaderCore::take_next(void* sample, SampleMeta* meta) {
  fdds::SampleInfo info;
  while (impl_->reader->take_next_sample(sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;  // dispose / unregister notice
    if (meta != nullptr) {
      meta->source_timestamp_ns = static_cast<std::int64_t>(info.source_timestamp.seconds()) * 1000000000LL +
                                  static_cast<std::int64_t>(info.source_timestamp.nanosec());
    }
    return true;
  }
  return false;
}

int ReaderCore::matched() const {
  fdds::SubscriptionMatchedStatus s;
  impl_->reader->get_subscription_matched_status(s);
  return s.current_count;
}

bool ReaderCore::wait_for_matched(int count, std::chrono::milliseconds timeout) const {
  return poll_until([&] { return matched() >= count; }, timeout);
}

bool ReaderCore::wait_for_data(std::chrono::milliseconds timeout) {
  if (impl_->reader->get_unread_count() > 0) return true;
  return impl_->reader->wait_for_unread_message(to_duration(timeout));
}

}  // namespace finhil::dds::detail
