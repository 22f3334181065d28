// Typed RAII wrappers over the Cyclone DDS C API: Participant, Topic<T>, Writer<T>,
// Reader<T> (loan-safe typed take/read and raw-CDR take), WaitSet.
//
// T is an idlc-generated C struct (e.g. lvt_CameraFrame) with a TopicTraits<T>
// specialisation (dds/topics.h). Constructors throw dds::Error (start-up time); operations
// on live entities return Status.
#pragma once

#include <dds/dds.h>

#include <cassert>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dds/events.h"
#include "dds/qos.h"
#include "dds/security.h"
#include "dds/status.h"

namespace lvt::dds {

// Specialised in dds/topics.h for every topic type of the contract.
template <typename T>
struct TopicTraits;

// Owns one dds_entity_t; dds_delete on destruction deletes its children too (Cyclone
// semantics), so a child wrapper outliving its parent only meets an already-deleted handle,
// which dds_delete reports harmlessly.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}
  Entity& operator=(Entity&& other) noexcept {
    if (this != &other) {
      Reset();
      handle_ = std::exchange(other.handle_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity() { Reset(); }

  dds_entity_t handle() const { return handle_; }
  explicit operator bool() const { return handle_ > 0; }
  void Reset() {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = 0;
  }

 private:
  dds_entity_t handle_ = 0;
};

struct SecurityFiles;  // dds/security.h

// A domain participant. `config` is a Cyclone configuration (XML, or comma-separated
// file:// URIs as in CYCLONEDDS_URI); empty means dds::ChooseProfile(): CYCLONEDDS_URI if
// set, else the project's loopback profile, so a participant never falls back to Cyclone's
// built-in (LAN, multicast) default. The domain is created explicitly with that config once
// per process and domain id, and shared (reference-counted) by every Participant on it: the
// first one's config wins, and the domain lives until the last one is destroyed.
// With `security`, the participant is a secure one (DDS Security through its QoS
// properties, common/dds/security.h): Cyclone checks the files here, and a participant it
// refuses (bad signature, expired, no permission for this domain) throws.
class Participant {
 public:
  explicit Participant(dds_domainid_t domain_id,
                       const std::string& config = {},
                       const SecurityFiles* security = nullptr);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  dds_entity_t handle() const { return participant_.handle(); }
  dds_domainid_t domain_id() const { return domain_id_; }

 private:
  void ReleaseDomain();
  dds_domainid_t domain_id_;
  bool holds_domain_ = false;
  Entity participant_;
};

template <typename T>
class Topic {
 public:
  explicit Topic(const Participant& participant, std::string name = TopicTraits<T>::kName)
      : name_(std::move(name)),
        topic_(ThrowIfError(dds_create_topic(participant.handle(),
                                             TopicTraits<T>::Descriptor(),
                                             name_.c_str(),
                                             nullptr,
                                             nullptr),
                            "dds_create_topic(" + name_ + ")")) {}
  dds_entity_t handle() const { return topic_.handle(); }
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  Entity topic_;
};

// Endpoint base: owns the listener context at a stable heap address (Cyclone keeps a raw
// pointer to it) and deletes the entity before the context.
class Endpoint {
 public:
  const EventCounters& counters() const { return *context_->counters; }
  std::shared_ptr<EventCounters> shared_counters() const { return context_->counters; }
  dds_entity_t handle() const { return entity_.handle(); }
  const std::string& topic_name() const { return context_->topic; }

 protected:
  Endpoint(const std::string& topic, EventOptions options);
  ~Endpoint() { entity_.Reset(); }  // waits for running listener callbacks, then frees context
  Endpoint(Endpoint&&) = default;
  Endpoint& operator=(Endpoint&&) = default;

  // Order matters: a move-assignment replaces entity_ (deleting the old entity, which
  // waits for its listener callbacks) before the old context is freed.
  Entity entity_;
  std::unique_ptr<detail::ListenerContext> context_;
};

class WriterBase : public Endpoint {
 public:
  // Blocks until at least `count` readers matched or the timeout passed.
  Status WaitForReaders(uint32_t count, std::chrono::nanoseconds timeout) const;
  // Blocks until every matched reliable reader acknowledged all samples written so far.
  Status WaitForAcks(std::chrono::nanoseconds timeout) const;
  uint32_t matched_readers() const;

 protected:
  WriterBase(const Participant& participant,
             dds_entity_t topic,
             const std::string& topic_name,
             const dds_qos_t* qos,
             EventOptions options);
};

template <typename T>
class Writer : public WriterBase {
 public:
  Writer(const Participant& participant,
         const Topic<T>& topic,
         const QosOptions& qos_options = {},
         EventOptions options = {})
      : Writer(participant,
               topic,
               MakeWriterQos(TopicTraits<T>::kProfile, qos_options).get(),
               std::move(options)) {}
  // For the rare endpoint that needs a QoS outside the profiles (tests of incompatibility).
  Writer(const Participant& participant,
         const Topic<T>& topic,
         const dds_qos_t* qos,
         EventOptions options)
      : WriterBase(participant, topic.handle(), topic.name(), qos, std::move(options)) {}

  Status Write(const T& sample) const {
    return Status::FromReturn(dds_write(handle(), &sample), "dds_write(" + topic_name() + ")");
  }
  // Source timestamp = t_ns on the lab clock (for replays that keep original times).
  Status WriteAt(const T& sample, int64_t t_ns) const {
    return Status::FromReturn(dds_write_ts(handle(), &sample, t_ns),
                              "dds_write_ts(" + topic_name() + ")");
  }
  // The key's instance is retired (e.g. a unit removed from the lab).
  Status Dispose(const T& key_sample) const {
    return Status::FromReturn(dds_dispose(handle(), &key_sample),
                              "dds_dispose(" + topic_name() + ")");
  }
};

// One sample of a take/read: data is meaningful only when valid() (an invalid sample only
// reports an instance state change; its key fields are still filled).
template <typename T>
struct SampleRef {
  const T& data;
  const dds_sample_info_t& info;
  bool valid() const { return info.valid_data; }
  bool alive() const { return info.instance_state == DDS_IST_ALIVE; }
};

// The arrays a loan is taken into (sample pointers and infos, max_samples each). A reader
// keeps one spare set that every LoanedSamples gives back when it returns its loan, so a
// reader taken at the encoder rate allocates and clears nothing in the steady state.
struct LoanArrays {
  std::vector<void*> buffer;
  std::vector<dds_sample_info_t> infos;
};

// Samples loaned from the reader's cache: no copy, returned to Cyclone on destruction (so a
// forgotten dds_return_loan cannot leak, and no sample is touched after it is returned).
template <typename T>
class LoanedSamples {
 public:
  LoanedSamples() = default;
  // `home` (may be empty) is where the arrays go back to after the loan, if it still exists.
  LoanedSamples(dds_entity_t reader,
                LoanArrays arrays,
                int32_t count,
                std::weak_ptr<LoanArrays> home)
      : reader_(reader), arrays_(std::move(arrays)), count_(count), home_(home) {}
  LoanedSamples(LoanedSamples&& other) noexcept
      : reader_(std::exchange(other.reader_, 0)),
        arrays_(std::move(other.arrays_)),
        count_(std::exchange(other.count_, 0)),
        home_(std::move(other.home_)) {}
  LoanedSamples& operator=(LoanedSamples&& other) noexcept {
    if (this != &other) {
      Return();
      reader_ = std::exchange(other.reader_, 0);
      arrays_ = std::move(other.arrays_);
      count_ = std::exchange(other.count_, 0);
      home_ = std::move(other.home_);
    }
    return *this;
  }
  LoanedSamples(const LoanedSamples&) = delete;
  LoanedSamples& operator=(const LoanedSamples&) = delete;
  ~LoanedSamples() { Return(); }

  size_t size() const { return count_ > 0 ? static_cast<size_t>(count_) : 0; }
  bool empty() const { return size() == 0; }
  SampleRef<T> operator[](size_t i) const {
    assert(i < size());
    return {*static_cast<const T*>(arrays_.buffer[i]), arrays_.infos[i]};
  }

  class Iterator {
   public:
    Iterator(const LoanedSamples* s, size_t i) : s_(s), i_(i) {}
    SampleRef<T> operator*() const { return (*s_)[i_]; }
    Iterator& operator++() {
      ++i_;
      return *this;
    }
    bool operator!=(const Iterator& o) const { return i_ != o.i_; }

   private:
    const LoanedSamples* s_;
    size_t i_;
  };
  Iterator begin() const { return {this, 0}; }
  Iterator end() const { return {this, size()}; }

 private:
  void Return() {
    if (reader_ > 0 && count_ > 0) dds_return_loan(reader_, arrays_.buffer.data(), count_);
    reader_ = 0;
    count_ = 0;
    if (const std::shared_ptr<LoanArrays> home = home_.lock();
        home && home->buffer.capacity() < arrays_.buffer.capacity())
      std::swap(*home, arrays_);
    home_.reset();
  }
  dds_entity_t reader_ = 0;
  LoanArrays arrays_;
  int32_t count_ = 0;
  std::weak_ptr<LoanArrays> home_;
};

// One serialized sample as it travelled: CDR bytes including the 4-byte encapsulation
// header (Cyclone pads to 4 bytes and records the pad in the options field).
struct RawSample {
  std::vector<uint8_t> cdr;
  dds_sample_info_t info;
  bool valid() const { return info.valid_data; }  // false: key-only (state change), cdr = key
};

class ReaderBase : public Endpoint {
 public:
  // Blocks until at least `count` writers matched or the timeout passed.
  Status WaitForWriters(uint32_t count, std::chrono::nanoseconds timeout) const;
  // Blocks until an unread sample is in the cache (true) or the timeout passed (false).
  bool WaitForData(std::chrono::nanoseconds timeout) const;
  uint32_t matched_writers() const;
  // Raw CDR of up to max_samples samples (taken: removed from the cache), for the recorder.
  Status TakeRaw(std::vector<RawSample>& out, int32_t max_samples = 64) const;

 protected:
  ReaderBase(const Participant& participant,
             dds_entity_t topic,
             const std::string& topic_name,
             const dds_qos_t* qos,
             EventOptions options);
  // Shared by Take and Read: the loan is obtained by passing buffer[0] == nullptr.
  Status LoanInto(bool take, int32_t max_samples, LoanArrays& arrays, int32_t& count) const;
  // The arrays of the next loan (shared: a loan gives them back only while the reader lives).
  std::shared_ptr<LoanArrays> spare_arrays_ = std::make_shared<LoanArrays>();

 private:
  Entity read_condition_;
  Entity waitset_;
};

template <typename T>
class Reader : public ReaderBase {
 public:
  Reader(const Participant& participant,
         const Topic<T>& topic,
         const QosOptions& qos_options = {},
         EventOptions options = {})
      : Reader(participant,
               topic,
               MakeReaderQos(TopicTraits<T>::kProfile, qos_options).get(),
               std::move(options)) {}
  Reader(const Participant& participant,
         const Topic<T>& topic,
         const dds_qos_t* qos,
         EventOptions options)
      : ReaderBase(participant, topic.handle(), topic.name(), qos, std::move(options)) {}

  // Removes up to max_samples samples from the cache and lends them to the caller.
  LoanedSamples<T> Take(int32_t max_samples = 64, Status* status = nullptr) const {
    return Loan(true, max_samples, status);
  }
  // Like Take but leaves them in the cache (marked read): for state topics whose newest
  // sample per key is the state (ServiceStatus, UnitCalibration).
  LoanedSamples<T> Read(int32_t max_samples = 64, Status* status = nullptr) const {
    return Loan(false, max_samples, status);
  }

 private:
  LoanedSamples<T> Loan(bool take, int32_t max_samples, Status* status) const {
    LoanArrays arrays = std::exchange(*spare_arrays_, LoanArrays{});
    int32_t count = 0;
    Status s = LoanInto(take, max_samples, arrays, count);
    if (status) *status = s;
    if (!s.ok()) return {};
    return LoanedSamples<T>(handle(), std::move(arrays), count, spare_arrays_);
  }
};

// Waits on several readers/conditions at once; Wake() interrupts a Wait from another thread
// (e.g. on shutdown).
class WaitSet {
 public:
  explicit WaitSet(const Participant& participant);
  // Attaches the entity's status/read condition; `token` comes back from Wait when it fires.
  Status Attach(dds_entity_t entity, dds_attach_t token);
  // Attaches a condition that fires when `reader` has unread data.
  Status AttachDataAvailable(const ReaderBase& reader, dds_attach_t token);
  // Tokens of what fired; empty on timeout or wake.
  std::vector<dds_attach_t> Wait(std::chrono::nanoseconds timeout, Status* status = nullptr);
  void Wake();

 private:
  Entity waitset_;
  Entity guard_;
  std::vector<Entity> conditions_;
  std::vector<dds_attach_t> tokens_;
  size_t attached_ = 0;  // attachments besides the guard
  static constexpr dds_attach_t kGuardToken = -1;
};

}  // namespace lvt::dds
