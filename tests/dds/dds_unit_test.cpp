// In-process tests of the DDS layer: QoS profiles, string/sequence helpers, bounded-sequence
// overflow, raw CDR take and the CDR codec. Domain 14 (loopback profile from ctest).
#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_sertype.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <iostream>
#include <random>
#include <set>
#include <thread>

#include "dds/cdr.h"
#include "dds/entities.h"
#include "dds/qos.h"
#include "dds/sample_util.h"
#include "dds/security.h"
#include "dds/topics.h"
#include "dds/unit_topic.h"
#include "fixture_samples.h"

namespace lvt::dds {
namespace {

constexpr dds_domainid_t kDomain = 14;
using namespace std::chrono_literals;

TEST(DdsQos, DeadlineFollowsRate) {
  QosOptions q;
  EXPECT_EQ(DeadlineNs(q), 0);
  q.rate_hz = 200.0;
  EXPECT_EQ(DeadlineNs(q), 7'500'000);  // 1.5 periods of 5 ms
  q.deadline_periods = 1.0;
  q.rate_hz = 10.0;
  EXPECT_EQ(DeadlineNs(q), 100'000'000);
  Qos w = MakeWriterQos(QosProfile::kSensorStream, q);
  dds_duration_t deadline = 0;
  ASSERT_TRUE(dds_qget_deadline(w.get(), &deadline));
  EXPECT_EQ(deadline, 100'000'000);
}

TEST(DdsQos, ProfilesHaveTheirContract) {
  struct Expect {
    QosProfile profile;
    dds_durability_kind_t durability;
    int32_t depth;
  };
  for (const Expect& e : {Expect{QosProfile::kSensorStream, DDS_DURABILITY_VOLATILE, 32},
                          Expect{QosProfile::kCommand, DDS_DURABILITY_VOLATILE, 8},
                          Expect{QosProfile::kDurableState, DDS_DURABILITY_TRANSIENT_LOCAL, 1},
                          Expect{QosProfile::kStatus, DDS_DURABILITY_TRANSIENT_LOCAL, 1}}) {
    for (bool writer : {true, false}) {
      Qos q = writer ? MakeWriterQos(e.profile) : MakeReaderQos(e.profile);
      dds_durability_kind_t dur;
      ASSERT_TRUE(dds_qget_durability(q.get(), &dur));
      EXPECT_EQ(dur, e.durability) << ProfileName(e.profile);
      dds_history_kind_t hist;
      int32_t depth = 0;
      ASSERT_TRUE(dds_qget_history(q.get(), &hist, &depth));
      EXPECT_EQ(hist, DDS_HISTORY_KEEP_LAST);
      // Sensor-stream writers keep the retransmission reserve (qos.cpp kSensorWriterDepth).
      const int32_t want = writer && e.profile == QosProfile::kSensorStream ? 256 : e.depth;
      EXPECT_EQ(depth, want) << ProfileName(e.profile) << (writer ? " writer" : " reader");
      dds_reliability_kind_t rel;
      dds_duration_t blocking;
      ASSERT_TRUE(dds_qget_reliability(q.get(), &rel, &blocking));
      EXPECT_EQ(rel, DDS_RELIABILITY_RELIABLE);
      dds_liveliness_kind_t live;
      dds_duration_t lease;
      ASSERT_TRUE(dds_qget_liveliness(q.get(), &live, &lease));
      EXPECT_EQ(live, DDS_LIVELINESS_AUTOMATIC);
      if (!writer) {
        EXPECT_EQ(lease, DDS_INFINITY);  // accepts any offered lease
      }
    }
  }
  QosOptions lossless;
  lossless.keep_all = true;
  Qos q = MakeReaderQos(QosProfile::kSensorStream, lossless);
  dds_history_kind_t hist;
  int32_t depth;
  ASSERT_TRUE(dds_qget_history(q.get(), &hist, &depth));
  EXPECT_EQ(hist, DDS_HISTORY_KEEP_ALL);
}

// The contract of docs/topics.md, checked against the generated type descriptors: every
// topic type is @final (XCDR1, the CDR Foxglove decodes) and has exactly the documented key
// fields.
template <typename T>
void ExpectContract(const std::vector<std::string>& keys, QosProfile profile) {
  const dds_topic_descriptor_t* d = TopicTraits<T>::Descriptor();
  SCOPED_TRACE(TopicTraits<T>::kName);
  EXPECT_EQ(TopicTraits<T>::kProfile, profile);
  ASSERT_EQ(d->m_nkeys, keys.size());
  for (size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(std::string(d->m_keys[i].m_name), keys[i]);
  enum ddsi_sertype_extensibility ext = DDSI_SERTYPE_EXT_FINAL;
  ASSERT_TRUE(dds_stream_extensibility(d->m_ops, &ext));
  EXPECT_EQ(ext, DDSI_SERTYPE_EXT_FINAL);
}

TEST(DdsContract, KeysExtensibilityAndProfilesAsDocumented) {
  using P = QosProfile;
  ExpectContract<lvt_CameraFrame>({"unit_id"}, P::kSensorStream);
  ExpectContract<lvt_MirrorState>({"unit_id"}, P::kSensorStream);
  ExpectContract<lvt_MirrorCommand>({"unit_id"}, P::kCommand);
  ExpectContract<lvt_Markers3D>({}, P::kSensorStream);
  ExpectContract<lvt_RigidBodyPose>({"body_name"}, P::kSensorStream);
  ExpectContract<lvt_UnitCalibration>({"unit_id"}, P::kDurableState);
  ExpectContract<lvt_ServiceStatus>({"service", "instance_id"}, P::kStatus);
  ExpectContract<lvt_CameraRaw>({"unit_id"}, P::kSensorStream);
  ExpectContract<lvt_EncoderSample>({"unit_id"}, P::kSensorStream);
  ExpectContract<lvt_ServoCommand>({"unit_id"}, P::kCommand);
  ExpectContract<lvt_RigCommand>({"device", "unit_id"}, P::kCommand);
  ExpectContract<lvt_RigState>({"device", "unit_id"}, P::kDurableState);
  ExpectContract<lvt_GroundTruth>({}, P::kSensorStream);
}

TEST(DdsSampleUtil, StringsAreBoundedNotTruncated) {
  char field[33];
  EXPECT_TRUE(SetString(field, std::string(32, 'a')).ok());
  EXPECT_EQ(GetString(field).size(), 32u);
  Status s = SetString(field, std::string(33, 'b'));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("bound 32"), std::string::npos) << s.message();
  EXPECT_EQ(GetString(field), "");
}

TEST(DdsStatus, CarriesRetcodeText) {
  Status s = Status::FromReturn(DDS_RETCODE_TIMEOUT, "dds_wait_for_acks(X)");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message(),
            std::string("dds_wait_for_acks(X): ") + dds_strretcode(DDS_RETCODE_TIMEOUT));
  EXPECT_TRUE(Status::FromReturn(5, "x").ok());
  EXPECT_THROW(ThrowIfError(DDS_RETCODE_BAD_PARAMETER, "y"), Error);
}

class DdsInProcess : public ::testing::Test {
 protected:
  Participant participant_{kDomain};
};

TEST_F(DdsInProcess, BoundedSequenceOverflowIsAClearError) {
  Topic<lvt_CameraFrame> topic(participant_);
  Writer<lvt_CameraFrame> writer(participant_, topic);
  Reader<lvt_CameraFrame> reader(participant_, topic);
  ASSERT_TRUE(writer.WaitForReaders(1, 5s).ok());
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  test::MakeFrame(1, 0, markers, frame);
  markers.resize(lvt_MAX_MARKERS + 1);
  BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
  Status s = writer.Write(frame);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), DDS_RETCODE_BAD_PARAMETER);
  EXPECT_NE(s.message().find("CameraFrame"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("bound"), std::string::npos) << s.message();
  // Exactly at the bound is fine, and the writer still works after the refusal.
  markers.resize(lvt_MAX_MARKERS);
  BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
  ASSERT_TRUE(writer.Write(frame).ok());
  ASSERT_TRUE(reader.WaitForData(5s));
  auto samples = reader.Take();
  ASSERT_EQ(samples.size(), 1u);  // the refused sample never reached the reader
  EXPECT_EQ(samples[0].data.markers._length, lvt_MAX_MARKERS);
}

// Random CameraFrames through the writer, taken raw: the bytes on the wire equal the local
// encoding, and decode back to the sample field by field.
TEST_F(DdsInProcess, RawCdrMatchesCodecAndDecodes) {
  Topic<lvt_CameraFrame> topic(participant_, "CameraFrameRawTest");
  Writer<lvt_CameraFrame> writer(participant_, topic);
  Reader<lvt_CameraFrame> reader(participant_, topic);
  ASSERT_TRUE(writer.WaitForReaders(1, 5s).ok());
  std::mt19937 rng(20261213);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<lvt_CameraMarker> markers;
    lvt_CameraFrame frame{};
    test::MakeFrame(1 + trial % 4, rng(), markers, frame);
    markers.resize(rng() % (lvt_MAX_MARKERS + 1));  // 0..128 markers
    BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
    frame.principal_distance_su = std::uniform_real_distribution<double>(100, 5000)(rng);
    ASSERT_TRUE(writer.Write(frame).ok());
    ASSERT_TRUE(reader.WaitForData(5s));
    std::vector<RawSample> raw;
    ASSERT_TRUE(reader.TakeRaw(raw).ok());
    ASSERT_EQ(raw.size(), 1u);
    ASSERT_TRUE(raw[0].valid());
    std::vector<uint8_t> local;
    ASSERT_TRUE(EncodeCdr(frame, local).ok());
    EXPECT_EQ(raw[0].cdr, local) << "trial " << trial;
    EXPECT_EQ(raw[0].cdr[1], 0x01) << "final types travel as XCDR1 CDR_LE";
    DecodedSample<lvt_CameraFrame> decoded;
    ASSERT_TRUE(decoded.Decode(raw[0].cdr).ok());
    const lvt_CameraFrame& d = decoded.get();
    EXPECT_EQ(d.unit_id, frame.unit_id);
    EXPECT_EQ(d.frame_seq, frame.frame_seq);
    EXPECT_EQ(d.principal_distance_su, frame.principal_distance_su);
    ASSERT_EQ(d.markers._length, markers.size());
    for (size_t k = 0; k < markers.size(); ++k) {
      EXPECT_EQ(d.markers._buffer[k].marker_id, markers[k].marker_id);
      EXPECT_EQ(d.markers._buffer[k].u_normalized, markers[k].u_normalized);
      EXPECT_EQ(d.markers._buffer[k].t_sample_ns, markers[k].t_sample_ns);
    }
  }
}

// Corrupted and truncated recordings are refused, never read out of bounds.
TEST(DdsCdr, MalformedBytesAreRefused) {
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  test::MakeFrame(2, 9, markers, frame);
  std::vector<uint8_t> good;
  ASSERT_TRUE(EncodeCdr(frame, good).ok());
  {
    DecodedSample<lvt_CameraFrame> d;
    ASSERT_TRUE(d.Decode(good).ok());
  }
  std::mt19937 rng(7);
  int refused = 0;
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<uint8_t> bad = good;
    if (trial % 2 == 0) {
      bad.resize(rng() % good.size());
    } else {
      for (int flips = 0; flips < 4; ++flips) bad[rng() % bad.size()] = static_cast<uint8_t>(rng());
    }
    DecodedSample<lvt_CameraFrame> d;
    if (!d.Decode(bad).ok()) ++refused;
  }
  EXPECT_GT(refused, 250);  // every truncation and most corruptions are caught
  // Encoding a sequence beyond its IDL bound is refused, as dds_write refuses it.
  std::vector<lvt_CameraMarker> many(lvt_MAX_MARKERS + 1);
  lvt_CameraFrame big = frame;
  BorrowSequence(big.markers, std::span<lvt_CameraMarker>(many));
  std::vector<uint8_t> bytes;
  EXPECT_FALSE(EncodeCdr(big, bytes).ok());
}

TEST_F(DdsInProcess, WaitSetWakesAndReportsData) {
  Topic<lvt_MirrorCommand> topic(participant_);
  Writer<lvt_MirrorCommand> writer(participant_, topic);
  Reader<lvt_MirrorCommand> reader(participant_, topic);
  WaitSet ws(participant_);
  ASSERT_TRUE(ws.AttachDataAvailable(reader, 7).ok());
  EXPECT_TRUE(ws.Wait(20ms).empty());
  std::thread waker([&] {
    std::this_thread::sleep_for(50ms);
    ws.Wake();
  });
  EXPECT_TRUE(ws.Wait(10s).empty());  // woken, nothing fired
  waker.join();
  ASSERT_TRUE(writer.WaitForReaders(1, 5s).ok());
  lvt_MirrorCommand cmd{};
  cmd.unit_id = 2;
  cmd.mode = lvt_MIRROR_GOTO;
  cmd.target_angle_rad = 0.5;
  ASSERT_TRUE(SetString(cmd.issuer, "test").ok());
  ASSERT_TRUE(writer.Write(cmd).ok());
  auto fired = ws.Wait(5s);
  ASSERT_EQ(fired.size(), 1u);
  EXPECT_EQ(fired[0], 7);
  auto samples = reader.Take();
  ASSERT_EQ(samples.size(), 1u);
  EXPECT_EQ(samples[0].data.target_angle_rad, 0.5);
  EXPECT_EQ(GetString(samples[0].data.issuer), "test");
}

// A per-unit service's reader on a UnitTopic sees its unit only; a loan taken from it may be
// returned after the reader is gone (its spare arrays are not touched then).
TEST_F(DdsInProcess, UnitTopicKeepsOneUnitAndALoanMayOutliveItsReader) {
  Topic<lvt_EncoderSample> all_units(participant_);
  Writer<lvt_EncoderSample> writer(participant_, all_units);
  UnitTopic<lvt_EncoderSample> unit2(participant_, 2);
  auto reader = std::make_unique<Reader<lvt_EncoderSample>>(
      participant_, unit2, QosOptions{.history_depth = 64});
  ASSERT_TRUE(writer.WaitForReaders(1, 5s).ok());
  for (int k = 0; k < 4; ++k) {
    for (int unit = 1; unit <= 3; ++unit) {
      lvt_EncoderSample s{};
      s.unit_id = unit;
      s.seq = static_cast<std::uint64_t>(k);
      s.t_ns = 1000 + k;
      ASSERT_TRUE(writer.Write(s).ok());
    }
  }
  std::multiset<int> units;
  const auto give_up = std::chrono::steady_clock::now() + 5s;
  while (units.size() < 4 && std::chrono::steady_clock::now() < give_up) {
    reader->WaitForData(100ms);
    for (const auto& s : reader->Take())
      if (s.valid()) units.insert(s.data.unit_id);
  }
  EXPECT_EQ(units, (std::multiset<int>{2, 2, 2, 2}));
  EXPECT_TRUE(reader->Take().empty()) << "no other unit's sample reached the reader";

  lvt_EncoderSample last{};
  last.unit_id = 2;
  last.seq = 9;
  ASSERT_TRUE(writer.Write(last).ok());
  ASSERT_TRUE(reader->WaitForData(5s));
  LoanedSamples<lvt_EncoderSample> loan = reader->Take();
  ASSERT_EQ(loan.size(), 1u);
  EXPECT_EQ(loan[0].data.seq, 9u);
  reader.reset();  // the loan is returned after its reader is gone: no use of freed memory
}

TEST_F(DdsInProcess, IncompatibleQosIsCountedNotSilent) {
  Topic<lvt_ServiceStatus> topic(participant_, "StatusIncompatibleTest");
  // A volatile writer cannot serve a TRANSIENT_LOCAL reader (requested > offered).
  Qos volatile_qos(dds_create_qos());
  dds_qset_durability(volatile_qos.get(), DDS_DURABILITY_VOLATILE);
  Writer<lvt_ServiceStatus> writer(participant_, topic, volatile_qos.get(), EventOptions{});
  auto counters = std::make_shared<EventCounters>();
  Reader<lvt_ServiceStatus> reader(
      participant_, topic, QosOptions{}, EventOptions{counters, {}, {}});
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (counters->incompatible_qos == 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_GE(counters->incompatible_qos.load(), 1u);
  EXPECT_EQ(reader.matched_writers(), 0u);
}

// A reader whose resource limits are full rejects samples, and says so in its counters.
TEST_F(DdsInProcess, SampleRejectedIsCounted) {
  Topic<lvt_EncoderSample> topic(participant_, "EncoderRejectTest");
  Qos writer_qos = MakeWriterQos(QosProfile::kSensorStream);
  dds_qset_reliability(writer_qos.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  Writer<lvt_EncoderSample> writer(participant_, topic, writer_qos.get(), EventOptions{});
  Qos reader_qos = MakeReaderQos(QosProfile::kSensorStream);
  dds_qset_reliability(reader_qos.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(reader_qos.get(), DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_resource_limits(reader_qos.get(), 4, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  auto counters = std::make_shared<EventCounters>();
  std::atomic<int> rejected_events{0};
  Reader<lvt_EncoderSample> reader(participant_,
                                   topic,
                                   reader_qos.get(),
                                   EventOptions{counters,
                                                [&](const Event& e) {
                                                  if (e.kind == EventKind::kSampleRejected)
                                                    ++rejected_events;
                                                },
                                                {}});
  ASSERT_TRUE(writer.WaitForReaders(1, 5s).ok());
  lvt_EncoderSample sample{};
  sample.unit_id = 1;
  for (int i = 0; i < 10; ++i) {
    sample.seq = static_cast<uint64_t>(i);
    ASSERT_TRUE(writer.Write(sample).ok());
  }
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (counters->sample_rejected < 6 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(counters->sample_rejected.load(), 6u);  // 10 written, room for 4
  EXPECT_GE(rejected_events.load(), 1);
  EXPECT_EQ(reader.Take().size(), 4u);
}

// The writer side counts offered-deadline misses too (a silent producer knows it is late).
TEST_F(DdsInProcess, OfferedDeadlineMissIsCounted) {
  Topic<lvt_MirrorState> topic(participant_, "MirrorDeadlineTest");
  QosOptions q;
  q.rate_hz = 50.0;  // deadline 30 ms
  Writer<lvt_MirrorState> writer(participant_, topic, q);
  lvt_MirrorState state{};
  state.unit_id = 5;
  ASSERT_TRUE(writer.Write(state).ok());
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (writer.counters().deadline_missed < 3 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_GE(writer.counters().deadline_missed.load(), 3u);
}

// Participants on one domain share it: destroying the first must not take the second's
// domain away (a service may hold several).
TEST(DdsParticipant, DomainIsSharedAndOutlivesTheFirstParticipant) {
  auto first = std::make_unique<Participant>(kDomain);
  Participant second(kDomain);
  Topic<lvt_MirrorCommand> topic(second, "SharedDomainTest");
  Writer<lvt_MirrorCommand> writer(second, topic);
  Reader<lvt_MirrorCommand> reader(second, topic);
  first.reset();
  ASSERT_TRUE(writer.WaitForReaders(1, 5s).ok());
  lvt_MirrorCommand cmd{};
  cmd.unit_id = 9;
  ASSERT_TRUE(writer.Write(cmd).ok());
  ASSERT_TRUE(reader.WaitForData(5s));
  EXPECT_EQ(reader.Take().size(), 1u);
}

TEST(DdsParticipant, BadDomainConfigNamesTheProblem) {
  try {
    Participant p(kDomain,
                  "<CycloneDDS><Domain><General><NoSuchElement/></General></Domain></CycloneDDS>");
    FAIL() << "an invalid configuration was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dds_create_domain"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lvt::dds

namespace lvt::dds {
namespace {

// The sizes docs/topics.md quotes, measured from the encoder that matches the wire bytes.
TEST(DdsCdr, LargestSampleSizes) {
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  test::MakeFrame(1, 0, markers, frame);
  markers.resize(lvt_MAX_MARKERS);
  BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
  std::vector<uint8_t> bytes;
  ASSERT_TRUE(EncodeCdr(frame, bytes).ok());
  std::cout << "[measured] CameraFrame with 128 markers: " << bytes.size() << " bytes\n";
  EXPECT_LT(bytes.size(), 10'000u);
  test::CalibrationStorage storage;
  lvt_UnitCalibration calibration{};
  test::MakeCalibration(1, 1, storage, calibration);
  ASSERT_TRUE(EncodeCdr(calibration, bytes).ok());
  std::cout << "[measured] UnitCalibration with a 51 x 51 LUT: " << bytes.size() << " bytes\n";
  EXPECT_GT(bytes.size(), 2u * 51 * 51 * sizeof(double));
  EXPECT_LT(bytes.size(), 45'000u);
}

}  // namespace
}  // namespace lvt::dds

// The grants of a secure lab (dds/security.h): who may write what.
namespace lvt::dds {
namespace {

bool Has(const std::vector<std::string>& list, const std::string& topic) {
  return std::find(list.begin(), list.end(), topic) != list.end();
}

TEST(Security, IdentitiesAreTheLabsServicesAndUnits) {
  EXPECT_EQ(IdentityName("camera_gateway", 3, true), "camera_gateway-3");
  EXPECT_EQ(IdentityName("tracker", 0, false), "tracker");
  for (const char* good : {"labsim",
                           "tracker",
                           "recorder",
                           "calibrator",
                           "operator",
                           "camera_gateway-1",
                           "mirror_controller-16"}) {
    EXPECT_TRUE(GrantFor(good).has_value()) << good;
  }
  for (const char* bad : {"camera_gateway",
                          "camera_gateway-",
                          "camera_gateway-x",
                          "mirror_controller-1a",
                          "tracker-1",
                          "intruder",
                          ""}) {
    EXPECT_FALSE(GrantFor(bad).has_value()) << bad;
  }
}

TEST(Security, OnlyCalibratorAndOperatorCommandAndEveryTopicHasItsWriterAndReader) {
  const std::vector<std::string> identities = {"labsim",
                                               "tracker",
                                               "recorder",
                                               "calibrator",
                                               "operator",
                                               "camera_gateway-1",
                                               "mirror_controller-1"};
  std::set<std::string> written, read;
  for (const std::string& id : identities) {
    const TopicGrant grant = *GrantFor(id);
    for (const char* command : {"MirrorCommand", "RigCommand", "UnitCalibration"}) {
      EXPECT_EQ(Has(grant.publish, command), id == "calibrator" || id == "operator")
          << id << " " << command;
    }
    written.insert(grant.publish.begin(), grant.publish.end());
    read.insert(grant.subscribe.begin(), grant.subscribe.end());
  }
  // A gateway writes frames, not mirror states; a controller the reverse.
  EXPECT_TRUE(Has(GrantFor("camera_gateway-2")->publish, "CameraFrame"));
  EXPECT_FALSE(Has(GrantFor("camera_gateway-2")->publish, "MirrorState"));
  EXPECT_FALSE(Has(GrantFor("mirror_controller-2")->publish, "CameraFrame"));
  // Every topic of the lab is written and read by some identity (none forgotten).
  ForEachTopicType([&]<typename T>() {
    EXPECT_TRUE(written.count(TopicTraits<T>::kName)) << TopicTraits<T>::kName;
    EXPECT_TRUE(read.count(TopicTraits<T>::kName)) << TopicTraits<T>::kName;
  });
}

TEST(Security, DocumentsNameTheSubjectAndTheLabsDomain) {
  const std::string permissions = PermissionsXml(
      "tracker", *GrantFor("tracker"), 42, "2026-01-01T00:00:00", "2036-01-01T00:00:00");
  EXPECT_NE(permissions.find("<subject_name>CN=tracker,O=LargeVolumeTRACK</subject_name>"),
            std::string::npos);
  EXPECT_NE(permissions.find("<domains><id>42</id></domains>"), std::string::npos);
  EXPECT_NE(permissions.find("<default>DENY</default>"), std::string::npos);
  const std::string governance = GovernanceXml(42);
  EXPECT_NE(governance.find("<allow_unauthenticated_participants>false"), std::string::npos);
  EXPECT_NE(governance.find("<data_protection_kind>ENCRYPT"), std::string::npos);
  EXPECT_NE(governance.find("<domains><id>42</id></domains>"), std::string::npos);
}

}  // namespace
}  // namespace lvt::dds
