// report.json against its schema (web/ui/report.schema.json): every run variant's report fits
// it, and together they write every key it declares. A key added to the report and not to the
// schema fails here, and so does a key left in the schema that nothing writes any more.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "estimator_report.h"
#include "json_schema.h"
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

TEST(ReportSchema, EveryVariantFitsAndTogetherTheyWriteEveryKey) {
  const nlohmann::json schema = ReportSchema();
  SchemaCheck all;
  // With LiDAR, pictures and the ablation; without LiDAR; cancelled at its first snapshot.
  for (const Variant& v :
       {Variant{"full", true, true, true, false}, Variant{"no_lidar", false, false, false, false},
        Variant{"cancelled", true, false, false, true}}) {
    SchemaCheck check;
    CheckAgainstSchema(schema, RunReport(v), check);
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

}  // namespace
}  // namespace pipeslam
