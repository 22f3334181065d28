// mirror-truth-monitor: a debug aid for the live mirror controllers (docs/mirror-controller.md,
// "Trace"). Run next to `lvt demo` on the same domain: it writes, per GroundTruth instant and
// unit, the true mirror angle, the tracked markers the unit saw directly and those in reach but
// off its detector (the demo's in-view criterion), and the tracked markers' true centroid, so a
// controller trace (LVT_MIRROR_TRACE_DIR) can be read against what really happened.
//
//   mirror-truth-monitor --domain 111 --markers 1,2,3 --duration 60 --out truth.csv
#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <set>
#include <thread>

#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/sample_util.h"
#include "dds/topics.h"

int main(int argc, char** argv) {
  CLI::App app("write the virtual lab's GroundTruth per unit as CSV");
  int domain = 0;
  std::vector<int> markers;
  double duration_s = 60.0;
  std::string out_path;
  std::string profile;
  app.add_option("--domain", domain, "DDS domain")->required();
  app.add_option("--markers", markers, "tracked marker ids (empty: all)")->delimiter(',');
  app.add_option("--duration", duration_s, "seconds of wall time to record");
  app.add_option("--out", out_path, "CSV file")->required();
  app.add_option("--profile", profile, "Cyclone DDS profile URI");
  CLI11_PARSE(app, argc, argv);
  const std::set<int> tracked(markers.begin(), markers.end());
  auto is_tracked = [&](int id) { return tracked.empty() || tracked.count(id) > 0; };

  std::FILE* out = std::fopen(out_path.c_str(), "w");
  if (out == nullptr) {
    std::fprintf(stderr, "%s: cannot write\n", out_path.c_str());
    return 1;
  }
  std::fprintf(
      out, "t_ns,unit,angle_rad,encoder_angle_rad,direct,out_of_field,out_ids,cx,cy,cz,ax,ay\n");
  lvt::dds::Participant participant(domain, lvt::dds::ChooseProfile(profile));
  lvt::dds::Topic<lvt_GroundTruth> topic(participant);
  lvt::dds::QosOptions qos;
  qos.history_depth = 2000;
  lvt::dds::Reader<lvt_GroundTruth> reader(participant, topic, qos);
  // The first Markers3D solved with every unit: `lvt demo` scores from one second later.
  lvt::dds::Topic<lvt_Markers3D> markers_topic(participant);
  lvt::dds::Reader<lvt_Markers3D> markers_reader(participant, markers_topic, qos);
  std::size_t most_units = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s);
  while (std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    for (const auto& s : markers_reader.Take(2000)) {
      if (!s.valid() || s.data.units_used._length <= most_units) continue;
      most_units = s.data.units_used._length;
      std::fprintf(out,
                   "# first Markers3D with %zu units at t_ns %lld\n",
                   most_units,
                   static_cast<long long>(s.data.t_ns));
    }
    for (const auto& s : reader.Take(2000)) {
      if (!s.valid()) continue;
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      Eigen::Vector3d all = Eigen::Vector3d::Zero();  // every marker: the demo's area test
      int n = 0, n_all = 0;
      for (const auto& m : lvt::dds::ViewSequence(s.data.markers)) {
        all += Eigen::Vector3d(m.position_m[0], m.position_m[1], m.position_m[2]);
        ++n_all;
        if (!is_tracked(m.marker_id)) continue;
        c += Eigen::Vector3d(m.position_m[0], m.position_m[1], m.position_m[2]);
        ++n;
      }
      if (n > 0) c /= n;
      if (n_all > 0) all /= n_all;
      for (const auto& v : lvt::dds::ViewSequence(s.data.views)) {
        int direct = 0, off = 0;
        std::string off_ids;
        for (auto id : lvt::dds::ViewSequence(v.direct_marker_ids)) direct += is_tracked(id);
        for (auto id : lvt::dds::ViewSequence(v.out_of_field_marker_ids)) {
          if (!is_tracked(id)) continue;
          ++off;
          off_ids += (off_ids.empty() ? "" : " ") + std::to_string(id);
        }
        double angle = 0.0, encoder = 0.0;
        for (const auto& m : lvt::dds::ViewSequence(s.data.mirrors)) {
          if (m.unit_id != v.unit_id) continue;
          angle = m.angle_rad;
          encoder = m.encoder_angle_rad;
        }
        std::fprintf(out,
                     "%lld,%d,%.6f,%.6f,%d,%d,%s,%.4f,%.4f,%.4f,%.4f,%.4f\n",
                     static_cast<long long>(s.data.t_ns),
                     v.unit_id,
                     angle,
                     encoder,
                     direct,
                     off,
                     off_ids.c_str(),
                     c.x(),
                     c.y(),
                     c.z(),
                     all.x(),
                     all.y());
      }
    }
    std::fflush(out);
  }
  std::fclose(out);
  return 0;
}
