#include "dds/entities.h"

#include <dds/ddsi/ddsi_serdata.h>

#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include "dds/profile.h"
#include "dds/security.h"

namespace lvt::dds {
namespace {

dds_duration_t ToDds(std::chrono::nanoseconds d) {
  return d.count() < 0 ? 0 : static_cast<dds_duration_t>(d.count());
}

// Polls a matched-count getter; Cyclone has no blocking "wait for match" call, and a waitset
// on the matched status would need its own entity per call for the same effect.
template <typename Getter>
Status WaitForCount(Getter get,
                    uint32_t count,
                    std::chrono::nanoseconds timeout,
                    const std::string& what) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    uint32_t current = 0;
    Status s = get(current);
    if (!s.ok()) return s;
    if (current >= count) return Status::Ok();
    if (std::chrono::steady_clock::now() >= deadline) {
      return Status::Error(DDS_RETCODE_TIMEOUT,
                           what + ": " + std::to_string(current) + " of " + std::to_string(count) +
                               " matched in time");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace

namespace {

// Explicitly created domains of this process, shared by the Participants on them.
struct DomainRef {
  dds_entity_t domain = 0;
  int users = 0;
};
std::mutex& DomainMutex() {
  static std::mutex m;
  return m;
}
std::map<dds_domainid_t, DomainRef>& Domains() {
  static std::map<dds_domainid_t, DomainRef> domains;
  return domains;
}

}  // namespace

namespace {

// Cyclone's builtin plugins and the files of one identity, as DDS Security's standard
// participant properties (the spec's PropertyQosPolicy; names in dds_security_api_defs.h).
void SetSecurityProperties(dds_qos_t* qos, const SecurityFiles& files) {
  const auto file_uri = [](const std::filesystem::path& p) {
    return "file:" + std::filesystem::absolute(p).string();
  };
  const std::pair<const char*, std::string> properties[] = {
      {"dds.sec.auth.library.path", "dds_security_auth"},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.crypto.library.path", "dds_security_crypto"},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
      {"dds.sec.access.library.path", "dds_security_ac"},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.auth.identity_ca", file_uri(files.identity_ca)},
      {"dds.sec.auth.identity_certificate", file_uri(files.identity_certificate)},
      {"dds.sec.auth.private_key", file_uri(files.private_key)},
      {"dds.sec.access.permissions_ca", file_uri(files.permissions_ca)},
      {"dds.sec.access.governance", file_uri(files.governance)},
      {"dds.sec.access.permissions", file_uri(files.permissions)},
  };
  for (const auto& [name, value] : properties) dds_qset_prop(qos, name, value.c_str());
}

}  // namespace

Participant::Participant(dds_domainid_t domain_id,
                         const std::string& config,
                         const SecurityFiles* security)
    : domain_id_(domain_id) {
  const std::string chosen = config.empty() ? ChooseProfile() : config;
  if (!chosen.empty()) {
    std::lock_guard lock(DomainMutex());
    DomainRef& ref = Domains()[domain_id];
    if (ref.users == 0) {
      const dds_entity_t domain = dds_create_domain(domain_id, chosen.c_str());
      // PRECONDITION_NOT_MET: the domain exists already (made implicitly by a participant
      // created outside this class); use it as it is.
      if (domain < 0 && domain != DDS_RETCODE_PRECONDITION_NOT_MET) {
        Domains().erase(domain_id);
        ThrowIfError(domain,
                     "dds_create_domain(" + std::to_string(domain_id) + ", " + chosen + ")");
      }
      ref.domain = domain > 0 ? domain : 0;
    }
    ++ref.users;
    holds_domain_ = true;
  }
  dds_qos_t* qos = nullptr;
  if (security != nullptr) {
    qos = dds_create_qos();
    SetSecurityProperties(qos, *security);
  }
  const dds_entity_t participant = dds_create_participant(domain_id, qos, nullptr);
  if (qos != nullptr) dds_delete_qos(qos);
  if (participant < 0) {
    ReleaseDomain();
    ThrowIfError(participant,
                 std::string(security ? "secure " : "") + "dds_create_participant(domain " +
                     std::to_string(domain_id) + ")");
  }
  participant_ = Entity(participant);
}

Participant::~Participant() {
  participant_.Reset();
  ReleaseDomain();
}

void Participant::ReleaseDomain() {
  if (!holds_domain_) return;
  holds_domain_ = false;
  std::lock_guard lock(DomainMutex());
  auto it = Domains().find(domain_id_);
  if (it == Domains().end()) return;
  if (--it->second.users == 0) {
    if (it->second.domain > 0) dds_delete(it->second.domain);
    Domains().erase(it);
  }
}

Endpoint::Endpoint(const std::string& topic, EventOptions options)
    : context_(std::make_unique<detail::ListenerContext>()) {
  context_->topic = topic;
  context_->counters =
      options.counters ? std::move(options.counters) : std::make_shared<EventCounters>();
  context_->on_event = std::move(options.on_event);
  context_->on_data_available = std::move(options.on_data_available);
}

WriterBase::WriterBase(const Participant& participant,
                       dds_entity_t topic,
                       const std::string& topic_name,
                       const dds_qos_t* qos,
                       EventOptions options)
    : Endpoint(topic_name, std::move(options)) {
  detail::Listener listener = detail::MakeWriterListener(context_.get());
  entity_ = Entity(ThrowIfError(dds_create_writer(participant.handle(), topic, qos, listener.get()),
                                "dds_create_writer(" + topic_name + ")"));
}

uint32_t WriterBase::matched_readers() const {
  dds_publication_matched_status_t s{};
  if (dds_get_publication_matched_status(handle(), &s) < 0) return 0;
  return s.current_count;
}

Status WriterBase::WaitForReaders(uint32_t count, std::chrono::nanoseconds timeout) const {
  return WaitForCount(
      [this](uint32_t& current) {
        dds_publication_matched_status_t s{};
        Status st = Status::FromReturn(dds_get_publication_matched_status(handle(), &s),
                                       "dds_get_publication_matched_status(" + topic_name() + ")");
        current = s.current_count;
        return st;
      },
      count,
      timeout,
      "WaitForReaders(" + topic_name() + ")");
}

Status WriterBase::WaitForAcks(std::chrono::nanoseconds timeout) const {
  return Status::FromReturn(dds_wait_for_acks(handle(), ToDds(timeout)),
                            "dds_wait_for_acks(" + topic_name() + ")");
}

ReaderBase::ReaderBase(const Participant& participant,
                       dds_entity_t topic,
                       const std::string& topic_name,
                       const dds_qos_t* qos,
                       EventOptions options)
    : Endpoint(topic_name, std::move(options)) {
  detail::Listener listener = detail::MakeReaderListener(context_.get());
  entity_ = Entity(ThrowIfError(dds_create_reader(participant.handle(), topic, qos, listener.get()),
                                "dds_create_reader(" + topic_name + ")"));
  read_condition_ = Entity(ThrowIfError(
      dds_create_readcondition(
          handle(), DDS_NOT_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ANY_INSTANCE_STATE),
      "dds_create_readcondition(" + topic_name + ")"));
  waitset_ = Entity(ThrowIfError(dds_create_waitset(participant.handle()),
                                 "dds_create_waitset(" + topic_name + ")"));
  ThrowIfError(dds_waitset_attach(waitset_.handle(), read_condition_.handle(), 0),
               "dds_waitset_attach(" + topic_name + ")");
}

uint32_t ReaderBase::matched_writers() const {
  dds_subscription_matched_status_t s{};
  if (dds_get_subscription_matched_status(handle(), &s) < 0) return 0;
  return s.current_count;
}

Status ReaderBase::WaitForWriters(uint32_t count, std::chrono::nanoseconds timeout) const {
  return WaitForCount(
      [this](uint32_t& current) {
        dds_subscription_matched_status_t s{};
        Status st = Status::FromReturn(dds_get_subscription_matched_status(handle(), &s),
                                       "dds_get_subscription_matched_status(" + topic_name() + ")");
        current = s.current_count;
        return st;
      },
      count,
      timeout,
      "WaitForWriters(" + topic_name() + ")");
}

bool ReaderBase::WaitForData(std::chrono::nanoseconds timeout) const {
  return dds_waitset_wait(waitset_.handle(), nullptr, 0, ToDds(timeout)) > 0;
}

Status ReaderBase::LoanInto(bool take,
                            int32_t max_samples,
                            LoanArrays& arrays,
                            int32_t& count) const {
  assert(max_samples > 0);
  std::vector<void*>& buffer = arrays.buffer;
  buffer.assign(static_cast<size_t>(max_samples), nullptr);  // nullptr: ask for a loan
  arrays.infos.resize(static_cast<size_t>(max_samples));
  std::vector<dds_sample_info_t>& infos = arrays.infos;
  const size_t n = static_cast<size_t>(max_samples);
  const uint32_t m = static_cast<uint32_t>(max_samples);
  const dds_return_t rc = take ? dds_take(handle(), buffer.data(), infos.data(), n, m)
                               : dds_read(handle(), buffer.data(), infos.data(), n, m);
  if (rc < 0) {
    count = 0;
    return Status::FromReturn(rc,
                              std::string(take ? "dds_take(" : "dds_read(") + topic_name() + ")");
  }
  count = rc;
  if (count == 0 && buffer[0] != nullptr) {
    // Cyclone may hand out the loan buffer even when nothing was taken; give it back now
    // (a LoanedSamples of size 0 would not).
    dds_return_loan(handle(), buffer.data(), 0);
  }
  return Status::Ok();
}

Status ReaderBase::TakeRaw(std::vector<RawSample>& out, int32_t max_samples) const {
  assert(max_samples > 0);
  std::vector<ddsi_serdata*> serdata(static_cast<size_t>(max_samples), nullptr);
  std::vector<dds_sample_info_t> infos(static_cast<size_t>(max_samples));
  const dds_return_t rc = dds_takecdr(
      handle(), serdata.data(), static_cast<uint32_t>(max_samples), infos.data(), DDS_ANY_STATE);
  if (rc < 0) return Status::FromReturn(rc, "dds_takecdr(" + topic_name() + ")");
  for (int32_t i = 0; i < rc; ++i) {
    ddsi_serdata* d = serdata[static_cast<size_t>(i)];
    RawSample sample;
    sample.info = infos[static_cast<size_t>(i)];
    const uint32_t size = ddsi_serdata_size(d);
    sample.cdr.resize(size);
    ddsi_serdata_to_ser(d, 0, size, sample.cdr.data());
    ddsi_serdata_unref(d);
    out.push_back(std::move(sample));
  }
  return Status::Ok();
}

WaitSet::WaitSet(const Participant& participant)
    : waitset_(ThrowIfError(dds_create_waitset(participant.handle()), "dds_create_waitset")),
      guard_(ThrowIfError(dds_create_guardcondition(participant.handle()),
                          "dds_create_guardcondition")) {
  ThrowIfError(dds_waitset_attach(waitset_.handle(), guard_.handle(), kGuardToken),
               "dds_waitset_attach(guard)");
}

Status WaitSet::Attach(dds_entity_t entity, dds_attach_t token) {
  const dds_return_t rc = dds_waitset_attach(waitset_.handle(), entity, token);
  if (rc >= 0) ++attached_;
  return Status::FromReturn(rc, "dds_waitset_attach");
}

Status WaitSet::AttachDataAvailable(const ReaderBase& reader, dds_attach_t token) {
  const dds_entity_t cond = dds_create_readcondition(
      reader.handle(), DDS_NOT_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ANY_INSTANCE_STATE);
  if (cond < 0)
    return Status::FromReturn(cond, "dds_create_readcondition(" + reader.topic_name() + ")");
  conditions_.emplace_back(cond);
  return Attach(cond, token);
}

std::vector<dds_attach_t> WaitSet::Wait(std::chrono::nanoseconds timeout, Status* status) {
  // Room for every attachment plus the guard, so one call reports all that fired.
  tokens_.assign(attached_ + 1, 0);
  const dds_return_t rc =
      dds_waitset_wait(waitset_.handle(), tokens_.data(), tokens_.size(), ToDds(timeout));
  if (status) *status = Status::FromReturn(rc, "dds_waitset_wait");
  std::vector<dds_attach_t> fired;
  for (dds_return_t i = 0; i < rc && static_cast<size_t>(i) < tokens_.size(); ++i) {
    if (tokens_[static_cast<size_t>(i)] == kGuardToken) {
      dds_set_guardcondition(guard_.handle(), false);  // re-arm
      continue;
    }
    fired.push_back(tokens_[static_cast<size_t>(i)]);
  }
  return fired;
}

void WaitSet::Wake() { dds_set_guardcondition(guard_.handle(), true); }

}  // namespace lvt::dds
