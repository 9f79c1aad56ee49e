#include "world/world_loader.h"
#include "world/network_validation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace pipeslam {
namespace {

const char* kValid =
    "format: pipeslam-world/1\n"           // 1
    "name: t\n"                            // 2
    "kind: pipes\n"                        // 3
    "inner_diameter_m: 0.6\n"              // 4
    "nodes:\n"                             // 5
    "  - {id: A, type: opening, at: [0, 0, 0]}\n"   // 6
    "  - {id: B, type: bend, at: [10, 0, 0], radius_m: 1.0}\n"  // 7
    "  - {id: C, type: opening, at: [10, 10, 0]}\n"  // 8
    "pipes:\n"                             // 9
    "  - [A, B]\n"                         // 10
    "  - [B, C]\n"                         // 11
    "routes:\n"                            // 12
    "  - {name: r, via: [A, B, C]}\n";     // 13

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(WorldLoader, ReadsAValidWorld) {
  const World w = LoadWorldText(kValid, "t.yaml");
  EXPECT_EQ(w.name, "t");
  ASSERT_EQ(w.network.nodes.size(), 3u);
  EXPECT_DOUBLE_EQ(w.network.nodes[1].bend_radius_m, 1.0);
  EXPECT_EQ(w.MissionRoute().via_nodes.size(), 3u);
}

TEST(WorldLoader, LoadsEveryBuiltinWorld) {
  for (const auto& name : BuiltinWorldNames()) {
    EXPECT_NO_THROW(LoadWorld(name)) << name;
  }
}

TEST(WorldLoader, IndexesThePipesAtEachNodeAsAScanFindsThem) {
  const World w = LoadWorld("kunming");
  ASSERT_EQ(w.network.pipes_at.size(), w.network.nodes.size());
  PipeNetwork unindexed = w.network;  // the same network without its index: BranchesAt scans
  unindexed.pipes_at.clear();
  for (int n = 0; n < static_cast<int>(w.network.nodes.size()); ++n) {
    const NodeBranches indexed = BranchesAt(w.network, n);
    const NodeBranches scanned = BranchesAt(unindexed, n);
    EXPECT_EQ(indexed.pipes, scanned.pipes) << w.network.nodes[n].id;
    EXPECT_EQ(indexed.neighbours, scanned.neighbours) << w.network.nodes[n].id;
    EXPECT_FALSE(indexed.pipes.empty());
  }
  // A pipe added after indexing makes the index stale: BranchesAt must see the new pipe.
  PipeNetwork grown = w.network;
  grown.pipes.push_back({0, 1, 0.6, 0});
  const NodeBranches at0 = BranchesAt(grown, 0);
  EXPECT_EQ(at0.pipes.back(), static_cast<int>(grown.pipes.size()) - 1);
}

struct Malformed {
  const char* what;
  std::string text;
  std::string expect;  // "<file>:<line>: <fragment>"
};

class MalformedWorld : public ::testing::TestWithParam<Malformed> {};

TEST_P(MalformedWorld, IsRefusedWithFileLineAndReason) {
  try {
    LoadWorldText(GetParam().text, "bad.yaml");
    FAIL() << "accepted: " << GetParam().what;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(GetParam().expect), std::string::npos)
        << "message was: " << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, MalformedWorld,
    ::testing::Values(
        Malformed{"yaml syntax", Replace(kValid, "  - [A, B]\n", "  - [A, B\n"), "bad.yaml:"},
        Malformed{"empty", "", "bad.yaml:1: the file is empty"},
        Malformed{"format", Replace(kValid, "pipeslam-world/1", "pipeslam-world/9"),
                  "bad.yaml:1: unsupported format"},
        Malformed{"unknown key", Replace(kValid, "name: t\n", "name: t\ncolour: red\n"),
                  "bad.yaml:3: unknown key 'colour'"},
        Malformed{"bad number", Replace(kValid, "[10, 0, 0]", "[ten, 0, 0]"),
                  "bad.yaml:7: node.at must be a number, got 'ten'"},
        Malformed{"bend without radius", Replace(kValid, ", radius_m: 1.0", ""),
                  "bad.yaml:7: bend 'B' needs radius_m"},
        Malformed{"unknown node", Replace(kValid, "[B, C]", "[B, Q]"),
                  "bad.yaml:11: pipe refers to unknown node 'Q'"},
        Malformed{"degree", Replace(kValid, "  - [B, C]\n", ""),
                  "bad.yaml:7: bend 'B' has 1 pipes, expected 2"},
        Malformed{"negative diameter", Replace(kValid, "inner_diameter_m: 0.6", "inner_diameter_m: -1"),
                  "bad.yaml:4: inner_diameter_m must be > 0"},
        Malformed{"bend too tight for pipe", Replace(kValid, "[10, 10, 0]", "[10, 0.9, 0]"),
                  "too short for its fittings"},
        Malformed{"slope", Replace(kValid, "[10, 10, 0]", "[10, 10, 8]"), "bad.yaml:11: pipe slope"},
        Malformed{"route gap", Replace(kValid, "via: [A, B, C]", "via: [A, C]"),
                  "bad.yaml:13: route 'r': no pipe between 'A' and 'C'"},
        Malformed{"route end", Replace(kValid, "via: [A, B, C]", "via: [A, B]"),
                  "bad.yaml:13: route 'r' must start and end at openings"},
        Malformed{"duplicate id", Replace(kValid, "{id: C,", "{id: A,"),
                  "bad.yaml:8: duplicate node id 'A'"},
        Malformed{"probability", std::string(kValid) + "sensors:\n  ultrasonic: {outlier_probability: 1.5}\n",
                  "bad.yaml:15: sensors.ultrasonic.outlier_probability must be within [0, 1]"},
        // 1e300 reached the ray caster as an Embree assertion; settings are bounded at load.
        Malformed{"absurd noise", std::string(kValid) + "sensors:\n  imu: {gyro_noise_density: 1e300}\n",
                  "bad.yaml:15: sensors.imu.gyro_noise_density must be at most 1 (no sensor or robot is that far off)"},
        Malformed{"absurd speed", std::string(kValid) + "mission: {mover_speed_m_s: 1e308}\n",
                  "bad.yaml:14: mission.mover_speed_m_s must be at most 5"},
        Malformed{"1 mm bore", Replace(kValid, "inner_diameter_m: 0.6", "inner_diameter_m: 0.001"),
                  "bad.yaml:4: inner_diameter_m must be within [0.2, 10] m"},
        Malformed{"huge coordinate", Replace(kValid, "at: [10, 10, 0]", "at: [1e308, 10, 0]"),
                  "bad.yaml:8: node.at must be within 1000 km of the origin"},
        Malformed{"10 000 km pipe", Replace(Replace(kValid, "at: [10, 10, 0]", "at: [10, 999000, 0]"), "at: [0, 0, 0]", "at: [0, -999000, 0]"),
                  "km: at most 100 km"},
        Malformed{"invalid UTF-8 name", Replace(kValid, "name: t", "name: \"t\xff\xfe\""),
                  "bad.yaml:2: name is not valid UTF-8"},
        Malformed{"unknown sensor key", std::string(kValid) + "sensors:\n  imu: {rate: 100}\n",
                  "bad.yaml:15: unknown key 'rate' in sensors.imu"},
        Malformed{"kind", Replace(kValid, "kind: pipes", "kind: tunnel"),
                  "bad.yaml:3: kind must be 'pipes' or 'room'"},
        Malformed{"mission route", std::string(kValid) + "mission: {route: nowhere}\n",
                  "mission route 'nowhere' not defined"},
        Malformed{"noise preset", std::string(kValid) + "noise: quiet\n",
                  "bad.yaml:14: noise: unknown preset 'quiet' (datasheet, paper, stress)"}));

// A preset sets the figures; the world's sensors: keys override single ones on top of it.
TEST(WorldLoader, NoisePresetsSetTheSensorsAndOverridesStayOnTop) {
  const World datasheet = LoadWorldText(kValid, "t.yaml");
  EXPECT_EQ(datasheet.noise_preset, "datasheet");
  EXPECT_EQ(datasheet.sensors.imu.bias_model, BiasModel::kGaussMarkov);
  EXPECT_NEAR(datasheet.sensors.imu.gyro_bias_instability, 14.5 * M_PI / 180.0 / 3600.0, 1e-8);
  const World paper = LoadWorldText(std::string(kValid) + "noise: paper\n", "t.yaml");
  EXPECT_EQ(paper.sensors.imu.bias_model, BiasModel::kConstant);
  EXPECT_TRUE(paper.sensors.imu.reports_orientation);
  EXPECT_NEAR(paper.sensors.imu.gyro_noise_density, 2e-4 / std::sqrt(200.0), 1e-9);
  EXPECT_EQ(paper.sensors.encoder.wheel_radius_tolerance, 0.0);
  EXPECT_EQ(paper.slip.straight_events_per_km, 0.0);
  const World stress = LoadWorldText(std::string(kValid) +
                                         "noise: stress\nsensors:\n  imu: {gyro_random_walk: 4e-5}\n",
                                     "t.yaml");
  EXPECT_EQ(stress.sensors.imu.bias_model, BiasModel::kRandomWalk);
  EXPECT_DOUBLE_EQ(stress.sensors.imu.gyro_random_walk, 4e-5);
}

TEST(WorldLoader, MissingFileNamesThePath) {
  try {
    LoadWorld("/nonexistent/world.yaml");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/world.yaml"), std::string::npos);
  }
}

TEST(WorldLoader, JunctionWithAllBranchesOnOneSideIsRefused) {
  const std::string text =
      "format: pipeslam-world/1\nname: t\nkind: pipes\ninner_diameter_m: 0.5\nnodes:\n"
      "  - {id: T, type: tee, at: [0, 0, 0]}\n"
      "  - {id: A, type: opening, at: [10, 0, 0]}\n  - {id: B, type: opening, at: [0, 10, 0]}\n"
      "  - {id: C, type: opening, at: [7, 7, 0]}\n"
      "pipes:\n  - [T, A]\n  - [T, B]\n  - [T, C]\nroutes:\n  - {name: r, via: [A, T, B]}\n";
  try {
    LoadWorldText(text, "y.yaml");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("y.yaml:6:"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pipeslam
