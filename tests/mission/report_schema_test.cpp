// report.json against its schema (web/ui/report.schema.json): every run variant's report fits
// it, and together they write every key it declares. A key added to the report and not to the
// schema fails here, and so does a key left in the schema that nothing writes any more.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "estimator_report.h"
#include "json_schema.h"
#include "report_sections.h"
#include "run_job.h"
#include "world/world_loader.h"
#include "world_info.h"

namespace pipeslam {
namespace {

nlohmann::json ReportSchema() {
  std::ifstream in(std::string(PIPESLAM_WEB_DIR) + "/report.schema.json");
  if (!in) throw std::runtime_error("web/ui/report.schema.json: cannot be read");
  return nlohmann::json::parse(in);
}

struct Variant {
  std::string name;
  bool lidar = true, images = false, ablation = false, cancel = false;
};

nlohmann::json RunReport(const Variant& v) {
  const World world = LoadWorld("room");
  RunSpec spec;
  spec.world_yaml = ReadWorldText(world);
  spec.world_source = world.source_path;
  spec.out = std::filesystem::temp_directory_path() / ("pipeslam_report_schema_" + v.name);
  spec.seed = 1;
  spec.lidar = v.lidar;
  spec.images = v.images;
  spec.ablation = v.ablation;
  spec.overwrite = true;
  RunHooks hooks;
  if (v.cancel) hooks.observer = [](const std::string&, const MissionSnapshot&) { return false; };
  const RunOutcome outcome = ExecuteRun(spec, hooks);
  std::ifstream in(spec.out / "report.json");
  const nlohmann::json written = nlohmann::json::parse(in);
  EXPECT_EQ(written, outcome.report) << v.name << ": report.json is the outcome's report";
  std::filesystem::remove_all(spec.out);
  return written;
}

// The report's readers see its figures through report_sections.h's types: each section read
// back and written again is the section the run wrote, key for key.
void ExpectSectionsReadBack(const std::string& variant, const nlohmann::json& report) {
  const ReportFigures f = ReadReportFigures(report);
  for (const auto& [method, ape] : f.ape) {
    EXPECT_EQ(StatisticsJson(ape), report["methods"][method]["ape"]) << variant << " " << method;
  }
  for (const auto& [name, robots] : f.ablation) {
    for (const auto& [robot, ape] : robots) {
      EXPECT_EQ(StatisticsJson(ape), report["ablation"][name][robot]["ape"])
          << name << " " << robot;
    }
  }
  for (const auto& [robot, n] : f.online_nees) {
    EXPECT_EQ(ToJson(n), report["missions"]["cooperative"]["online_nees"][robot])
        << variant << " " << robot;
  }
  for (const auto& [name, m] : f.maps) {
    const nlohmann::json& written = report["map"][name];
    EXPECT_EQ(m.points, written["points"].get<std::size_t>());
    const nlohmann::json global = ToJson(m.global);
    for (const auto& [key, value] : global.items()) {
      EXPECT_EQ(value, written[key]) << name << "." << key;
    }
    ASSERT_TRUE(m.local.has_value());
    EXPECT_EQ(ToJson(*m.local), written["local"]) << variant << " " << name;
  }
  if (f.icp_peer) {
    EXPECT_EQ(ToJson(*f.icp_peer), report["map"]["icp_lidar_only"]) << variant;
  }
  ASSERT_TRUE(f.run_timing.has_value()) << variant;
  EXPECT_EQ(ToJson(*f.run_timing), report["timing"]["run"]) << variant;
  ASSERT_TRUE(f.verdict.has_value()) << variant;
  EXPECT_EQ(ToJson(*f.verdict), report["verdict"]) << variant;
  // What the variant holds is read: a map and the peer with LiDAR, the ablation when asked.
  EXPECT_EQ(f.maps.size(), report.contains("map") ? report["map"].count("cooperative") +
                                                        report["map"].count("baseline")
                                                  : 0u);
  EXPECT_EQ(f.icp_peer.has_value(), report.contains("map") &&
                                        report["map"].contains("icp_lidar_only") &&
                                        !report["map"]["icp_lidar_only"].is_null());
  std::size_t with_ape = 0;
  for (const auto& [method, m] : report["methods"].items()) with_ape += m.contains("ape") ? 1 : 0;
  EXPECT_EQ(f.ape.size(), with_ape) << variant;
}

TEST(ReportSchema, EveryVariantFitsAndTogetherTheyWriteEveryKey) {
  const nlohmann::json schema = ReportSchema();
  SchemaCheck all;
  // With LiDAR, pictures and the ablation; without LiDAR; cancelled at its first snapshot.
  for (const Variant& v :
       {Variant{"full", true, true, true, false}, Variant{"no_lidar", false, false, false, false},
        Variant{"cancelled", true, false, false, true}}) {
    SchemaCheck check;
    const nlohmann::json report = RunReport(v);
    CheckAgainstSchema(schema, report, check);
    ExpectSectionsReadBack(v.name, report);
    for (const std::string& e : check.errors) ADD_FAILURE() << v.name << " run: " << e;
    all.properties_used.insert(check.properties_used.begin(), check.properties_used.end());
  }
  // A trajectory that cannot be compared with its truth: the method's "error".
  SchemaCheck method;
  CheckAgainstSchema(schema, TrajectoryErrorJson({}, {}), method, "#/$defs/method");
  EXPECT_TRUE(method.errors.empty());
  EXPECT_TRUE(method.properties_used.count("#/$defs/method/properties/error"));
  all.properties_used.insert(method.properties_used.begin(), method.properties_used.end());
  for (const std::string& p : SchemaProperties(schema)) {
    EXPECT_TRUE(all.properties_used.count(p)) << p << " is in the schema, and no run writes it";
  }
}

TEST(ReportSchema, AKeyTheSchemaDoesNotKnowIsCaught) {
  const nlohmann::json schema = ReportSchema();
  nlohmann::json method = TrajectoryErrorJson({}, {});
  method["ape_typo"] = 1.0;
  SchemaCheck check;
  CheckAgainstSchema(schema, method, check, "#/$defs/method");
  ASSERT_EQ(check.errors.size(), 1u);
  EXPECT_EQ(check.errors[0], "/: unknown key 'ape_typo'");
}

// A report written before the map's far points were counted still reads: it had none sampled.
TEST(ReportSections, AnOlderReportWithoutTheFarPointsReads) {
  MapQuality q;
  q.rmse_m = 0.12;
  nlohmann::json map = ToJson(q);
  map["points"] = 10;
  map.erase("far_points");
  map.erase("far_points_measured");
  const MapFigures read = MapFromJson(map);
  EXPECT_EQ(read.global.far_points, 0u);
  EXPECT_EQ(read.global.rmse_m, 0.12);
  map["far_points"] = "many";
  EXPECT_THROW(MapFromJson(map), std::invalid_argument);
}

// A report whose section lacks a figure, or holds one of another type, is refused naming it.
TEST(ReportSections, AFigureMissingOrMistypedIsNamed) {
  nlohmann::json report = {
      {"methods", {{"baseline", {{"ape", StatisticsJson(ErrorStatistics{})}}}}}};
  EXPECT_EQ(ReadReportFigures(report).ape.count("baseline"), 1u);
  report["methods"]["baseline"]["ape"]["rmse"] = "0.3";
  try {
    ReadReportFigures(report);
    ADD_FAILURE() << "a text rmse was read";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("\"methods.baseline.ape.rmse\" is not of its type"),
              std::string::npos)
        << e.what();
  }
  report["methods"]["baseline"]["ape"].erase("rmse");
  try {
    ReadReportFigures(report);
    ADD_FAILURE() << "an APE without rmse was read";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "report: \"methods.baseline.ape.rmse\" is missing");
  }
}

}  // namespace
}  // namespace pipeslam
