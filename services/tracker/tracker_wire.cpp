#include "tracker_wire.h"

#include "dds/sample_util.h"
#include "geometry/row_major.h"

namespace lvt::tracker {

// The core's quality is cast to the IDL enum when a marker is written.
static_assert(static_cast<int>(kPointOk) == lvt_POINT_OK);
static_assert(static_cast<int>(kPointHighSkew) == lvt_POINT_HIGH_SKEW);
static_assert(static_cast<int>(kPointExtrapolated) == lvt_POINT_EXTRAPOLATED);
static_assert(static_cast<int>(kPointRejectedByBody) == lvt_POINT_REJECTED_BY_BODY);
static_assert(static_cast<int>(kPointReflectionUncorrected) == lvt_POINT_REFLECTION_UNCORRECTED);

void FrameFromSample(const lvt_CameraFrame& sample, FrameInput& out) {
  out.unit_id = sample.unit_id;
  out.frame_seq = sample.frame_seq;
  out.t_exposure_start_ns = sample.t_exposure_start_ns;
  out.t_exposure_end_ns = sample.t_exposure_end_ns;
  out.principal_distance_su = sample.principal_distance_su;
  out.markers.clear();
  for (const lvt_CameraMarker& m : dds::ViewSequence(sample.markers)) {
    MarkerObservation o;
    o.marker_id = m.marker_id;
    o.usable = m.status == lvt_MARKER_OK;
    o.normalized = Eigen::Vector2d(m.u_normalized, m.v_normalized);
    o.intensity = m.intensity;
    o.t_sample_ns = m.t_sample_ns;
    out.markers.push_back(o);
  }
}

void ToSamples(const Solution& solution, SolutionSamples& out) {
  const std::size_t n = solution.markers.size();
  out.marker_samples_.assign(n, lvt_Marker3D{});
  out.marker_units_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const MarkerSolution& m = solution.markers[i];
    lvt_Marker3D& s = out.marker_samples_[i];
    s.marker_id = static_cast<std::uint16_t>(m.marker_id);
    s.quality = static_cast<lvt_Marker3DQuality>(m.quality);
    geometry::ToArray(m.position_m, s.position_m);
    s.skew_normalized = m.skew_normalized;
    s.rms_ray_distance_m = m.rms_ray_distance_m;
    s.t_sample_ns = m.t_sample_ns;
    out.marker_units_[i].assign(m.unit_ids.begin(), m.unit_ids.end());
    dds::BorrowSequence(s.unit_ids, std::span<std::int32_t>(out.marker_units_[i]));
  }
  out.units_used_.assign(solution.units_used.begin(), solution.units_used.end());
  out.units_stale_.assign(solution.units_stale.begin(), solution.units_stale.end());
  lvt_Markers3D& markers = out.markers_;
  markers = lvt_Markers3D{};
  markers.seq = solution.seq;
  markers.t_ns = solution.t_ns;
  dds::BorrowSequence(markers.units_used, std::span<std::int32_t>(out.units_used_));
  dds::BorrowSequence(markers.units_stale, std::span<std::int32_t>(out.units_stale_));
  dds::BorrowSequence(markers.markers, std::span<lvt_Marker3D>(out.marker_samples_));

  out.poses_.clear();
  out.body_marker_ids_.resize(solution.bodies.size());
  for (std::size_t b = 0; b < solution.bodies.size(); ++b) {
    const BodySolution& body = solution.bodies[b];
    lvt_RigidBodyPose pose{};
    if (!dds::SetString(pose.body_name, body.name).ok()) continue;
    pose.seq = solution.seq;
    pose.t_ns = solution.t_ns;
    pose.valid = body.valid;
    pose.method = body.from_rays ? lvt_POSE_FROM_RAYS : lvt_POSE_FROM_POINTS;
    geometry::ToRowMajor(body.global_from_body.rotation, pose.global_from_body_rotation);
    geometry::ToArray(body.global_from_body.translation, pose.global_from_body_translation_m);
    pose.rms_residual_m = body.rms_residual_m;
    std::vector<std::uint16_t>& ids = out.body_marker_ids_[b];
    ids.assign(body.marker_ids.begin(), body.marker_ids.end());
    dds::BorrowSequence(pose.marker_ids, std::span<std::uint16_t>(ids));
    out.poses_.push_back(pose);
  }
}

geometry::RigidTransform GlobalFromBody(const lvt_RigidBodyPose& pose) {
  return {geometry::FromRowMajor(pose.global_from_body_rotation),
          geometry::FromArray(pose.global_from_body_translation_m)};
}

void MirrorSamplesFromState(const lvt_MirrorState& state,
                            std::vector<std::pair<std::int64_t, double>>& out) {
  out.clear();
  for (const lvt_MirrorAngleSample& a : dds::ViewSequence(state.samples))
    out.emplace_back(a.t_ns, a.encoder_angle_rad);
  if (out.empty()) out.emplace_back(state.t_ns, state.encoder_angle_rad);
}

}  // namespace lvt::tracker
