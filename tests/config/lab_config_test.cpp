// Lab config loading and validation (config/lab_config.h, read with config/toml_reader.h).
// Every refusal must name the file and the key.
#include "config/lab_config.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "../fuzz/fuzz_inputs.h"
#include "config/toml_access.h"
#include "process_util.h"

namespace lvt::config {
namespace {

// A lab config as data, rendered to TOML, so a test can drop or change one key and know
// exactly which key path the error must name.
struct Section {
  std::string header;  // "[lab]", "[[unit]]", "[unit.mirror_drive]", ...
  std::string path;    // key path prefix used in errors: "lab", "unit[0]", ...
  std::vector<std::pair<std::string, std::string>> keys;
};

std::string Render(const std::vector<Section>& sections) {
  std::string text;
  for (const Section& s : sections) {
    text += s.header + "\n";
    for (const auto& [k, v] : s.keys) text += k + " = " + v + "\n";
  }
  return text;
}

std::string Num(double v) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.17g", v);
  std::string s = text;
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

struct UnitValues {
  int id;
  double frame_rate_hz;
  double encoder_rate_hz;
  double max_speed_rad_s;
  double max_accel_rad_s2;
  double soft_min_rad;
  double soft_max_rad;
  std::int64_t counts;
};

std::vector<Section> LabSections(const std::vector<UnitValues>& units) {
  std::vector<Section> sections;
  sections.push_back({"[lab]", "lab", {{"name", "\"generated\""}, {"dds_domain", "32"}}});
  for (std::size_t i = 0; i < units.size(); ++i) {
    const UnitValues& u = units[i];
    const std::string path = "unit[" + std::to_string(i) + "]";
    sections.push_back({"[[unit]]",
                        path,
                        {{"id", std::to_string(u.id)},
                         {"camera", "\"selspot-" + std::to_string(u.id) + "\""},
                         {"frame_rate_hz", Num(u.frame_rate_hz)},
                         {"encoder_rate_hz", Num(u.encoder_rate_hz)}}});
    sections.push_back({"[unit.mirror_drive]",
                        path + ".mirror_drive",
                        {{"max_speed_rad_s", Num(u.max_speed_rad_s)},
                         {"max_accel_rad_s2", Num(u.max_accel_rad_s2)},
                         {"soft_limit_min_rad", Num(u.soft_min_rad)},
                         {"soft_limit_max_rad", Num(u.soft_max_rad)},
                         {"encoder_counts_per_rev", std::to_string(u.counts)}}});
  }
  sections.push_back({"[[body]]",
                      "body[0]",
                      {{"name", "\"pelvis\""},
                       {"marker_ids", "[1, 2, 3]"},
                       {"markers_m", "[[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]]"}}});
  return sections;
}

UnitValues DefaultUnit(int id) { return {id, 200.0, 1000.0, 12.566, 25.0, -3.1, 3.1, 655360}; }

ConfigResult Parse(const std::string& text) { return ParseLabConfig(text, "lab.toml", "/labs"); }

bool HasErrorAt(const ConfigResult& r, const std::string& key_path) {
  for (const ConfigError& e : r.errors) {
    if (e.key_path == key_path) return true;
  }
  return false;
}

std::string AllErrors(const ConfigResult& r) { return r.ErrorText(); }

TEST(LabConfig, FullExampleLoadsWithEveryValue) {
  const auto file = test::SourceDir() / "tests/config/data/lab_full.toml";
  const ConfigResult r = LoadLabConfig(file);
  ASSERT_TRUE(r.usable()) << AllErrors(r);
  const LabConfig& lab = *r.config;
  EXPECT_EQ(lab.name, "test-lab");
  EXPECT_EQ(lab.dds_domain, 31);
  EXPECT_EQ(lab.cyclonedds_profile,
            (test::SourceDir() / "tests/config/data/profile.xml").lexically_normal());
  ASSERT_EQ(lab.units.size(), 2u);
  EXPECT_EQ(lab.units[0].id, 1);
  EXPECT_EQ(lab.units[0].camera, "selspot-1");
  EXPECT_DOUBLE_EQ(lab.units[0].frame_rate_hz, 200.0);
  EXPECT_DOUBLE_EQ(lab.units[1].frame_rate_hz, 200.0);  // a TOML integer where a number goes
  EXPECT_EQ(lab.units[0].internal_calibration,
            (test::SourceDir() / "tests/config/data/calib/unit1-internal.json").lexically_normal());
  EXPECT_TRUE(lab.units[1].lvt_calibration.empty());
  EXPECT_DOUBLE_EQ(lab.units[0].mirror_drive.max_speed_rad_s, 12.566);
  EXPECT_DOUBLE_EQ(lab.units[0].mirror_drive.soft_limit_min_rad, -3.1);
  EXPECT_EQ(lab.units[0].mirror_drive.encoder_counts_per_rev, 655360);
  ASSERT_EQ(lab.bodies.size(), 2u);
  EXPECT_EQ(lab.bodies[0].marker_ids, (std::vector<int>{1, 2, 3, 4}));
  EXPECT_DOUBLE_EQ(lab.bodies[0].markers_m[3].z(), 0.05);
  const ServiceSection* tracker = lab.FindService("tracker");
  ASSERT_NE(tracker, nullptr);
  EXPECT_EQ(tracker->log_level.value_or(""), "debug");
  EXPECT_EQ(tracker->metrics_port, 9100);
  const ServiceSection* gateway = lab.FindService("camera-gateway");
  ASSERT_NE(gateway, nullptr);
  EXPECT_TRUE(gateway->per_unit);
  EXPECT_EQ(gateway->restart, RestartPolicy::kAlways);
  EXPECT_EQ(gateway->args, (std::vector<std::string>{"--driver", "sim"}));
  EXPECT_FALSE(lab.FindService("recorder")->enabled);
  // Service-specific keys through ServiceKeys; [sim] only through the opaque table.
  ServiceKeys keys(lab, "tracker");
  EXPECT_DOUBLE_EQ(keys.Number("skew_gate", 0.0, 0.0, 1.0), 0.01);
  EXPECT_EQ(keys.Int("absent", 42, 0, 100), 42);
  EXPECT_TRUE(keys.errors().empty());
  EXPECT_EQ(SimTable(lab)["seed"].value_or(0), 7);
  EXPECT_DOUBLE_EQ(SimTable(lab)["unit"]["1"]["mirror_tilt_rad"].value_or(0.0), 0.7854);
  EXPECT_EQ(ServiceTable(lab, "tracker")["skew_gate"].value_or(0.0), 0.01);
  // The hash is of the file bytes.
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(lab.hash, ConfigHash(bytes));
}

TEST(LabConfig, HashIsFnv1a64OfTheBytes) {
  // Published FNV-1a 64-bit test vectors.
  EXPECT_EQ(ConfigHash(""), "cbf29ce484222325");
  EXPECT_EQ(ConfigHash("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(ConfigHash("foobar"), "85944171f73967e8");
  // Any one-byte change changes the hash (property over random texts).
  std::mt19937 rng(11);
  for (int trial = 0; trial < 500; ++trial) {
    std::string text(1 + rng() % 200, ' ');
    for (char& c : text) c = static_cast<char>(32 + rng() % 95);
    std::string changed = text;
    const std::size_t i = rng() % text.size();
    changed[i] = static_cast<char>(changed[i] == 'x' ? 'y' : 'x');
    if (changed == text) continue;
    EXPECT_NE(ConfigHash(text), ConfigHash(changed)) << text;
    EXPECT_EQ(ConfigHash(text).size(), 16u);
  }
}

TEST(LabConfig, RandomValidLabsRoundTrip) {
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> rate(1.0, 5000.0);
  std::uniform_real_distribution<double> speed(0.1, 1000.0);
  std::uniform_real_distribution<double> limit(0.1, 3.1);
  for (int trial = 0; trial < 200; ++trial) {
    const int count = 1 + static_cast<int>(rng() % 6);
    std::vector<int> ids(20);
    for (int i = 0; i < 20; ++i) ids[static_cast<std::size_t>(i)] = i + 1;
    std::shuffle(ids.begin(), ids.end(), rng);
    std::vector<UnitValues> units;
    for (int i = 0; i < count; ++i) {
      units.push_back({ids[static_cast<std::size_t>(i)],
                       rate(rng),
                       rate(rng),
                       speed(rng),
                       rate(rng),
                       -limit(rng),
                       limit(rng),
                       1 + static_cast<std::int64_t>(rng() % 10000000)});
    }
    const ConfigResult r = Parse(Render(LabSections(units)));
    ASSERT_TRUE(r.usable()) << AllErrors(r);
    ASSERT_EQ(r.config->units.size(), units.size());
    for (std::size_t i = 0; i < units.size(); ++i) {
      const UnitConfig& got = r.config->units[i];
      EXPECT_EQ(got.id, units[i].id);
      EXPECT_EQ(got.frame_rate_hz, units[i].frame_rate_hz);  // %.17g round-trips exactly
      EXPECT_EQ(got.encoder_rate_hz, units[i].encoder_rate_hz);
      EXPECT_EQ(got.mirror_drive.max_accel_rad_s2, units[i].max_accel_rad_s2);
      EXPECT_EQ(got.mirror_drive.soft_limit_min_rad, units[i].soft_min_rad);
      EXPECT_EQ(got.mirror_drive.encoder_counts_per_rev, units[i].counts);
      EXPECT_EQ(r.config->FindUnit(units[i].id), &got);
    }
  }
}

TEST(LabConfig, EveryMissingRequiredKeyIsNamed) {
  // Drop each key of each section in turn, over random labs; the optional keys must not
  // produce an error, the required ones must produce exactly their own path.
  const std::set<std::string> optional = {"lab.dds_domain"};
  std::mt19937 rng(5);
  int checked = 0;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<UnitValues> units;
    const int count = 1 + static_cast<int>(rng() % 3);
    for (int i = 0; i < count; ++i) units.push_back(DefaultUnit(i + 1));
    const std::vector<Section> base = LabSections(units);
    for (std::size_t s = 0; s < base.size(); ++s) {
      for (std::size_t k = 0; k < base[s].keys.size(); ++k) {
        std::vector<Section> sections = base;
        const std::string key_path = base[s].path + "." + base[s].keys[k].first;
        sections[s].keys.erase(sections[s].keys.begin() + static_cast<std::ptrdiff_t>(k));
        const ConfigResult r = Parse(Render(sections));
        if (optional.count(key_path) != 0) {
          EXPECT_TRUE(r.usable()) << key_path << ": " << AllErrors(r);
          continue;
        }
        ASSERT_FALSE(r.usable()) << "dropping " << key_path << " was accepted";
        EXPECT_TRUE(HasErrorAt(r, key_path)) << key_path << " not named in:\n" << AllErrors(r);
        EXPECT_NE(AllErrors(r).find("lab.toml: " + key_path + ": missing required key"),
                  std::string::npos)
            << AllErrors(r);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100);
  // Whole sections: [lab] and a unit's mirror drive.
  std::vector<Section> no_lab = LabSections({DefaultUnit(1)});
  no_lab.erase(no_lab.begin());
  EXPECT_TRUE(HasErrorAt(Parse(Render(no_lab)), "lab"));
  std::vector<Section> no_drive = LabSections({DefaultUnit(1)});
  no_drive.erase(no_drive.begin() + 2);
  EXPECT_TRUE(HasErrorAt(Parse(Render(no_drive)), "unit[0].mirror_drive"));
}

TEST(LabConfig, WrongTypesAndRangesNameKeyAndValue) {
  struct Case {
    std::size_t section;
    std::string key;
    std::string value;
    std::string expected_text;  // the whole start of the message
  };
  // Sections: 0 lab, 1 unit[0], 2 unit[0].mirror_drive, 3 unit[1], 4 unit[1].mirror_drive, 5 body
  const std::vector<Case> cases = {
      {1,
       "frame_rate_hz",
       "\"fast\"",
       "lab.toml: unit[0].frame_rate_hz: expected a number in (0, 10000], got \"fast\""},
      {3,
       "frame_rate_hz",
       "-200.0",
       "lab.toml: unit[1].frame_rate_hz: expected a number in (0, 10000], got -200"},
      // The review's values (accepted at 40abead; the tracker then logged an incompatible
      // QoS for the 1e-300 Hz deadline).
      {3,
       "frame_rate_hz",
       "1e308",
       "lab.toml: unit[1].frame_rate_hz: expected a number in (0, 10000], got 1e+308"},
      {1,
       "encoder_rate_hz",
       "1e-300",
       "lab.toml: unit[0].encoder_rate_hz: expected a number in [0.1, 1e+06], got 1e-300"},
      {1,
       "encoder_rate_hz",
       "0",
       "lab.toml: unit[0].encoder_rate_hz: expected a number in [0.1, 1e+06], got 0"},
      {1, "id", "0", "lab.toml: unit[0].id: expected an integer in [1, 65535], got 0"},
      {1, "id", "1.5", "lab.toml: unit[0].id: expected an integer in [1, 65535], got 1.5"},
      {1, "camera", "3", "lab.toml: unit[0].camera: expected a non-empty string, got 3"},
      {0,
       "dds_domain",
       "300",
       "lab.toml: lab.dds_domain: expected an integer in [0, 232], got 300"},
      {0, "name", "true", "lab.toml: lab.name: expected a non-empty string, got true"},
      {2,
       "max_speed_rad_s",
       "\"12\"",
       "lab.toml: unit[0].mirror_drive.max_speed_rad_s: expected a number in (0, 1000], got "
       "\"12\""},
      {4,
       "soft_limit_max_rad",
       "-3.5",
       "lab.toml: unit[1].mirror_drive.soft_limit_max_rad: must be greater than "
       "soft_limit_min_rad"},
      {2,
       "encoder_counts_per_rev",
       "655360.5",
       "lab.toml: unit[0].mirror_drive.encoder_counts_per_rev: expected an integer"},
      {5,
       "marker_ids",
       "[1, 2, 200]",
       "lab.toml: body[0].marker_ids[2]: expected an integer in [0, 127], got 200"},
      {5,
       "markers_m",
       "[[0, 0, 0], [0.1, 0], [0, 0.1, 0]]",
       "lab.toml: body[0].markers_m[1]: expected [x, y, z]"},
      {5,
       "markers_m",
       "[[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]]",
       "lab.toml: body[0].markers_m: a rigid body needs at least three markers not on one line"},
      {5,
       "markers_m",
       "[[0, 0, 0], [0.1, 0, 0]]",
       "lab.toml: body[0].markers_m: has 2 points but marker_ids has 3"},
  };
  for (const Case& c : cases) {
    std::vector<Section> sections = LabSections({DefaultUnit(1), DefaultUnit(2)});
    bool replaced = false;
    for (auto& [k, v] : sections[c.section].keys) {
      if (k == c.key) {
        v = c.value;
        replaced = true;
      }
    }
    ASSERT_TRUE(replaced) << c.key;
    const ConfigResult r = Parse(Render(sections));
    ASSERT_FALSE(r.usable()) << c.key << " = " << c.value;
    EXPECT_EQ(r.errors.size(), 1u) << AllErrors(r);
    EXPECT_EQ(r.errors.front().ToString().rfind(c.expected_text, 0), 0u)
        << "got: " << r.errors.front().ToString() << "\nwanted: " << c.expected_text;
    EXPECT_GT(r.errors.front().line, 0);
  }
}

TEST(LabConfig, StructuralErrors) {
  // Unknown key (a typo) is named, and the key it should have been is missing.
  std::vector<Section> typo = LabSections({DefaultUnit(1)});
  typo[1].keys[2].first = "frame_rate";
  const ConfigResult r1 = Parse(Render(typo));
  EXPECT_TRUE(HasErrorAt(r1, "unit[0].frame_rate")) << AllErrors(r1);
  EXPECT_TRUE(HasErrorAt(r1, "unit[0].frame_rate_hz")) << AllErrors(r1);
  EXPECT_NE(AllErrors(r1).find("unit[0].frame_rate: unknown key (did you mean frame_rate_hz?)"),
            std::string::npos)
      << AllErrors(r1);
  // Duplicate unit ids and marker ids used by two bodies.
  const ConfigResult r2 = Parse(Render(LabSections({DefaultUnit(3), DefaultUnit(3)})));
  EXPECT_TRUE(HasErrorAt(r2, "unit[1].id")) << AllErrors(r2);
  std::vector<Section> two_bodies = LabSections({DefaultUnit(1)});
  two_bodies.push_back(two_bodies.back());
  two_bodies.back().path = "body[1]";
  two_bodies.back().keys[0].second = "\"thigh\"";
  const ConfigResult r3 = Parse(Render(two_bodies));
  EXPECT_TRUE(HasErrorAt(r3, "body[1].marker_ids[0]")) << AllErrors(r3);
  // Unknown top-level table.
  const ConfigResult r4 = Parse(Render(LabSections({DefaultUnit(1)})) + "[units]\nx = 1\n");
  EXPECT_TRUE(HasErrorAt(r4, "units")) << AllErrors(r4);
  // Syntax error: the line is reported.
  const ConfigResult r5 = Parse("[lab]\nname = \"x\"\nbroken = = 3\n");
  ASSERT_EQ(r5.errors.size(), 1u);
  EXPECT_EQ(r5.errors[0].line, 3);
  EXPECT_NE(r5.errors[0].ToString().find("lab.toml: not valid TOML"), std::string::npos);
  // Missing file.
  const ConfigResult r6 = LoadLabConfig("/nonexistent/lab.toml");
  ASSERT_FALSE(r6.usable());
  EXPECT_EQ(r6.ErrorText(), "/nonexistent/lab.toml: file not found");
  // The DDS profile must exist.
  std::vector<Section> profile = LabSections({DefaultUnit(1)});
  profile[0].keys.push_back({"cyclonedds_profile", "\"no-such-profile.xml\""});
  const ConfigResult r7 = Parse(Render(profile));
  EXPECT_TRUE(HasErrorAt(r7, "lab.cyclonedds_profile")) << AllErrors(r7);
  EXPECT_NE(AllErrors(r7).find("/labs/no-such-profile.xml"), std::string::npos);
  // Several errors are all reported at once.
  std::vector<Section> many = LabSections({DefaultUnit(1)});
  many[1].keys[2].second = "\"fast\"";
  many[2].keys[0].second = "-1.0";
  EXPECT_EQ(Parse(Render(many)).errors.size(), 2u);
}

// The room survey of the reflection model: [[surface]] reflectors and baffles, the floor frame
// they are given in, and the LED axes of a body; each bad value named.
TEST(LabConfig, SecuritySectionChoosesPlainOrSecure) {
  // Absent: plain, no PKI folder.
  const ConfigResult plain = Parse(Render(LabSections({DefaultUnit(1)})));
  ASSERT_TRUE(plain.usable()) << AllErrors(plain);
  EXPECT_FALSE(plain.config->security.secure);
  EXPECT_TRUE(plain.config->security.pki_dir.empty());
  // Secure, the folder relative to the lab file; `pki` when not given.
  std::vector<Section> secure = LabSections({DefaultUnit(1)});
  secure.insert(secure.begin() + 1, {"[lab.security]", "lab.security", {{"mode", "\"secure\""}}});
  const ConfigResult r1 = Parse(Render(secure));
  ASSERT_TRUE(r1.usable()) << AllErrors(r1);
  EXPECT_TRUE(r1.config->security.secure);
  EXPECT_EQ(r1.config->security.pki_dir.filename(), "pki");
  EXPECT_EQ(r1.config->security.pki_dir.parent_path(), r1.config->folder);
  // A misspelt mode or key is refused by name, never read as plain.
  secure[1].keys = {{"mode", "\"encrypted\""}};
  const ConfigResult r2 = Parse(Render(secure));
  EXPECT_TRUE(HasErrorAt(r2, "lab.security.mode")) << AllErrors(r2);
  secure[1].keys = {{"mode", "\"secure\""}, {"pki", "\"x\""}};
  const ConfigResult r3 = Parse(Render(secure));
  EXPECT_TRUE(HasErrorAt(r3, "lab.security.pki")) << AllErrors(r3);
}

TEST(LabConfig, SurfacesFloorFrameAndLedAxes) {
  const std::string lab = Render(LabSections({DefaultUnit(1)}));
  const std::string good =
      "[[surface]]\nname = \"floor\"\ncentre_m = [3.0, 1.0, 0.0]\nnormal = [0.0, 0.0, 0.9]\n"
      "up = [0.0, 1.0, 0.0]\nhalf_width_m = 6.0\nhalf_height_m = 5.0\nreflectance = 0.9\n"
      "refractive_index = 1.5\n"
      "[[surface]]\nname = \"baffle\"\nkind = \"baffle\"\ncentre_m = [3.0, -0.5, 0.07]\n"
      "normal = [0.0, 1.0, 0.0]\nup = [0.0, 0.0, 1.0]\nhalf_width_m = 4.0\nhalf_height_m = 0.07\n";
  const ConfigResult r = Parse(
      "[lab.floor_frame]\nreference_position_m = [2.2, 0.8]\nreference_height_m = 1.0\n"
      "reference_facing_deg = -90.0\n" +
      lab + good);
  ASSERT_TRUE(r.usable()) << AllErrors(r);
  ASSERT_EQ(r.config->surfaces.size(), 2u);
  const SurfaceConfig& floor = r.config->surfaces[0];
  EXPECT_FALSE(floor.baffle);
  EXPECT_TRUE(floor.normal.isApprox(Eigen::Vector3d::UnitZ()));  // normalised
  EXPECT_EQ(floor.refractive_index, 1.5);
  EXPECT_TRUE(r.config->surfaces[1].baffle);
  ASSERT_TRUE(r.config->floor_frame.has_value());
  EXPECT_NEAR(r.config->floor_frame->reference_facing_rad, -0.5 * 3.14159265358979, 1e-12);
  EXPECT_FALSE(Parse(lab).config->floor_frame.has_value());

  const auto errors_of = [&](const std::string& extra) { return AllErrors(Parse(lab + extra)); };
  EXPECT_NE(errors_of(good + "[[surface]]\nname = \"floor\"\ncentre_m = [0.0, 0.0, 0.0]\n"
                             "normal = [1.0, 0.0, 0.0]\nup = [0.0, 0.0, 1.0]\nhalf_width_m = 1.0\n"
                             "half_height_m = 1.0\nreflectance = 0.3\n")
                .find("surface[2].name: duplicate surface name \"floor\""),
            std::string::npos);
  const std::string bad_up =
      "[[surface]]\nname = \"p\"\ncentre_m = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\n"
      "up = [1.0, 0.0, 0.0]\nhalf_width_m = 1.0\nhalf_height_m = 1.0\nreflectance = 0.3\n";
  EXPECT_NE(errors_of(bad_up).find("surface[0].up: must be a unit vector in the surface's plane"),
            std::string::npos)
      << errors_of(bad_up);
  const std::string no_reflectance =
      "[[surface]]\nname = \"p\"\ncentre_m = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\n"
      "up = [0.0, 0.0, 1.0]\nhalf_width_m = 1.0\nhalf_height_m = 1.0\n";
  EXPECT_NE(errors_of(no_reflectance).find("surface[0].reflectance"), std::string::npos);
  EXPECT_NE(AllErrors(Parse("[lab.floor_frame]\nreference_position_m = [2.2, 0.8]\n" + lab))
                .find("lab.floor_frame.reference_height_m"),
            std::string::npos);
  // The floor's up as the calibration measured it: normalised, near the global y axis.
  const std::string frame =
      "[lab.floor_frame]\nreference_position_m = [2.2, 0.8]\nreference_height_m = 1.0\n"
      "reference_facing_deg = -90.0\n";
  const ConfigResult tilted = Parse(frame + "up_in_global = [-0.004, 0.999, 0.0]\n" + lab);
  ASSERT_TRUE(tilted.usable()) << AllErrors(tilted);
  ASSERT_TRUE(tilted.config->floor_frame->up_in_global.has_value());
  EXPECT_NEAR(tilted.config->floor_frame->up_in_global->norm(), 1.0, 1e-12);
  EXPECT_FALSE(r.config->floor_frame->up_in_global.has_value());
  EXPECT_NE(AllErrors(Parse(frame + "up_in_global = [0.0, 0.0, 1.0]\n" + lab))
                .find("lab.floor_frame.up_in_global: must be a unit vector within 25 degrees"),
            std::string::npos);

  // LED axes: one for the body, or one per marker, normalised; not both, not too few.
  std::vector<Section> axes = LabSections({DefaultUnit(1)});
  axes.back().keys.push_back({"led_axis", "[0.0, 0.0, -0.9]"});
  const ConfigResult one = Parse(Render(axes));
  ASSERT_TRUE(one.usable()) << AllErrors(one);
  const BodyConfig& body = one.config->bodies.back();
  ASSERT_EQ(body.led_axes.size(), body.marker_ids.size());
  EXPECT_TRUE(body.led_axes[0].isApprox(-Eigen::Vector3d::UnitZ()));
  axes.back().keys.push_back({"led_axes", "[[1.0, 0.0, 0.0]]"});
  EXPECT_NE(AllErrors(Parse(Render(axes))).find("not both"), std::string::npos);
  axes.back().keys.erase(axes.back().keys.end() - 2);
  EXPECT_NE(AllErrors(Parse(Render(axes))).find("led_axes: has 1 axes but marker_ids has"),
            std::string::npos)
      << AllErrors(Parse(Render(axes)));
}

// A [[body]] with 10000 marker ids hung lvt-tracker and lvt-camera-gateway for over 20 s at
// 40abead (a cubic collinearity check, one error per repeated id): a list longer than the
// lab's 128 markers is refused at once, with one error that says so.
TEST(LabConfig, OverLongMarkerListsAreRefusedAtOnce) {
  std::vector<Section> sections = LabSections({DefaultUnit(1)});
  std::string ids = "[", points = "[";
  for (int k = 0; k < 10000; ++k) {
    ids += (k ? ", " : "") + std::to_string(k % 128);
    points += std::string(k ? ", " : "") + "[" + std::to_string(k * 1e-3) + ", 0, 0]";
  }
  sections.back().keys = {
      {"name", "\"long\""}, {"marker_ids", ids + "]"}, {"markers_m", points + "]"}};
  const ConfigResult r = Parse(Render(sections));
  ASSERT_FALSE(r.usable());
  ASSERT_EQ(r.errors.size(), 2u) << AllErrors(r);
  EXPECT_EQ(r.errors[0].key_path, "body[0].marker_ids");
  EXPECT_NE(r.errors[0].message.find("has 10000 elements; at most 128 are allowed"),
            std::string::npos)
      << AllErrors(r);
  EXPECT_EQ(r.errors[1].key_path, "body[0].markers_m");
  // At the limit the check still refuses markers on one line, in linear time.
  ids = "[";
  points = "[";
  for (int k = 0; k < 128; ++k) {
    ids += (k ? ", " : "") + std::to_string(k);
    points += std::string(k ? ", " : "") + "[" + std::to_string(k * 1e-2) + ", 0, 0]";
  }
  sections.back().keys = {
      {"name", "\"line\""}, {"marker_ids", ids + "]"}, {"markers_m", points + "]"}};
  const ConfigResult line = Parse(Render(sections));
  ASSERT_FALSE(line.usable());
  EXPECT_TRUE(HasErrorAt(line, "body[0].markers_m")) << AllErrors(line);
  EXPECT_NE(AllErrors(line).find("three markers not on one line"), std::string::npos);
}

TEST(LabConfig, SimSectionIsNeverValidated) {
  const std::string text = Render(LabSections({DefaultUnit(1)})) +
                           "[sim]\nanything = \"goes\"\nframe_rate_hz = \"fast\"\n"
                           "[sim.unit.9]\nid = -4\nnested = [[1, \"a\"], {x = true}]\n";
  const ConfigResult r = Parse(text);
  ASSERT_TRUE(r.usable()) << AllErrors(r);
  EXPECT_EQ(SimTable(*r.config)["frame_rate_hz"].value_or(std::string()), "fast");
  EXPECT_EQ(SimTable(*r.config)["unit"]["9"]["id"].value_or(0), -4);
  // Without [sim] the table is empty, never null.
  const ConfigResult plain = Parse(Render(LabSections({DefaultUnit(1)})));
  EXPECT_TRUE(SimTable(*plain.config).empty());
}

TEST(LabConfig, ServiceSectionsAndKeys) {
  const std::string base = Render(LabSections({DefaultUnit(1), DefaultUnit(4)}));
  const ConfigResult bad = Parse(base +
                                 "[services.tracker]\nlog_level = \"loud\"\nmetrics_port = 70000\n"
                                 "restart = \"sometimes\"\nper_unit = \"yes\"\nargs = [1]\n"
                                 "metrics_address = \"999.1.1.1\"\n");
  EXPECT_TRUE(HasErrorAt(bad, "services.tracker.log_level")) << AllErrors(bad);
  EXPECT_TRUE(HasErrorAt(bad, "services.tracker.metrics_port")) << AllErrors(bad);
  EXPECT_TRUE(HasErrorAt(bad, "services.tracker.restart")) << AllErrors(bad);
  EXPECT_TRUE(HasErrorAt(bad, "services.tracker.per_unit")) << AllErrors(bad);
  EXPECT_TRUE(HasErrorAt(bad, "services.tracker.args[0]")) << AllErrors(bad);
  EXPECT_TRUE(HasErrorAt(bad, "services.tracker.metrics_address")) << AllErrors(bad);
  for (const char* address : {"127.0.0.1", "0.0.0.0", "::1"}) {
    const ConfigResult ok =
        Parse(base + "[services.tracker]\nmetrics_address = \"" + address + "\"\n");
    EXPECT_TRUE(ok.usable()) << address << ": " << AllErrors(ok);
  }
  const ConfigResult both = Parse(base + "[services.x]\nper_unit = true\ninstances = 2\n");
  EXPECT_TRUE(HasErrorAt(both, "services.x.instances")) << AllErrors(both);

  const ConfigResult good = Parse(base + "[services.tracker]\ngate = \"wide\"\nmax_rays = 3\n");
  ASSERT_TRUE(good.usable()) << AllErrors(good);
  ServiceKeys keys(*good.config, "tracker");
  EXPECT_EQ(keys.Int("max_rays", 2, 2, 8), 3);
  EXPECT_EQ(keys.Int("max_rays", 2, 5, 8), 2);  // out of range: fallback and an error
  EXPECT_DOUBLE_EQ(keys.Number("gate", 0.5, 0.0, 1.0), 0.5);
  ASSERT_EQ(keys.errors().size(), 2u);
  EXPECT_EQ(keys.errors()[0].ToString().rfind(
                "lab.toml: services.tracker.max_rays: expected an integer in [5, 8], got 3", 0),
            0u)
      << keys.errors()[0].ToString();
  EXPECT_EQ(keys.errors()[1].key_path, "services.tracker.gate");
  // A service with no section gets defaults and no errors.
  ServiceKeys none(*good.config, "recorder");
  EXPECT_EQ(none.String("path", "out.lvtrec"), "out.lvtrec");
  EXPECT_TRUE(none.errors().empty());
}

TEST(LabConfig, InstanceMustBeAUnitForPerUnitServices) {
  const ConfigResult r = Parse(Render(LabSections({DefaultUnit(1), DefaultUnit(4)})));
  ASSERT_TRUE(r.usable());
  EXPECT_FALSE(CheckInstance(*r.config, "camera-gateway", 4, true).has_value());
  EXPECT_FALSE(CheckInstance(*r.config, "tracker", 0, false).has_value());
  const auto error = CheckInstance(*r.config, "camera-gateway", 7, true);
  ASSERT_TRUE(error.has_value());
  EXPECT_EQ(error->key_path, "--instance");
  EXPECT_EQ(error->ToString(),
            "lab.toml: --instance: camera-gateway runs once per unit, but there is no [[unit]] "
            "with id = 7 (units in the file: 1, 4)");
  EXPECT_TRUE(CheckInstance(*r.config, "tracker", -1, false).has_value());
}

// The fuzzer's seeds and the inputs it once crashed or hung on (tests/fuzz/corpus/lab_config,
// tests/fuzz/regressions/lab_config; tests/fuzz/lab_config_fuzz.cpp): each gives errors or a
// usable config, read from the folder the fuzzer uses (deploy/labs).
TEST(LabConfig, FuzzRegressionInputsGiveErrorsOrAUsableConfig) {
  const auto files = test::KeptFuzzInputs("lab_config");
  ASSERT_FALSE(files.empty()) << "no inputs in tests/fuzz/corpus|regressions/lab_config";
  const std::filesystem::path folder =
      test::FuzzFolder().parent_path().parent_path() / "deploy" / "labs";
  for (const auto& path : files) {
    const ConfigResult r = ParseLabConfig(test::ReadFuzzInput(path), "fuzz-lab.toml", folder);
    if (!r.usable()) {
      EXPECT_FALSE(r.errors.empty()) << path;
    }
  }
}

}  // namespace
}  // namespace lvt::config
