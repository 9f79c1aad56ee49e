// Runs the real `pipeslam` binary as a user would.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>

#include "cad/cad_mesh.h"
#include "eval/tum_io.h"
#include "geometry/world_geometry.h"
#include "image.h"
#include "json_schema.h"
#include "world/world_loader.h"

namespace {

struct Result {
  int code = -1;
  std::string out;  // stdout and stderr
};

Result Pipeslam(const std::string& args, bool no_display = false, const std::string& wrapper = "") {
  const std::string command =
      std::string(no_display ? "env -u DISPLAY " : "") + wrapper + PIPESLAM_BINARY + " " + args + " 2>&1";
  Result r;
  FILE* p = popen(command.c_str(), "r");
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), buf.size(), p)) r.out += buf.data();
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

void WriteBinaryStl(pipeslam::TriangleMesh mesh, const std::filesystem::path& path, double scale) {
  for (auto& v : mesh.vertices) v *= scale;
  pipeslam::WriteBinaryStl(mesh, path);
}

std::filesystem::path Temp(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("pipeslam_cli_" + name);
  std::filesystem::remove_all(p);
  return p;
}

TEST(Cli, HelpAndUnknownCommand) {
  const Result help = Pipeslam("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("simulate --world W --out DIR"), std::string::npos);
  const Result bad = Pipeslam("fly");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("unknown command 'fly'"), std::string::npos);
}

TEST(Cli, WorldsJsonGivesTheKunmingFigures) {
  const Result r = Pipeslam("worlds --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  bool found = false;
  for (const auto& w : j) {
    if (w["name"] != "kunming") continue;
    found = true;
    EXPECT_NEAR(w["length_m"].get<double>(), 4000, 100);
    EXPECT_NEAR(w["longest_straight_m"].get<double>(), 2230, 10);
    EXPECT_EQ(w["junctions"]["tee"], 1);
    EXPECT_EQ(w["junctions"]["four-way"], 2);
    EXPECT_EQ(w["bends"], 9);
    EXPECT_DOUBLE_EQ(w["inner_diameter_m"].get<double>(), 1.016);
  }
  EXPECT_TRUE(found);
  EXPECT_EQ(Pipeslam("worlds").code, 0);
}

TEST(Cli, SimulateWritesTheRunFolderAndReplayAgrees) {
  const auto out = Temp("run");
  const Result r = Pipeslam("simulate --world simple-pipe --seed 3 --json --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["missions"]["cooperative"]["status"], "completed");
  EXPECT_EQ(summary["missions"]["baseline"]["status"], "completed");
  std::ifstream in(out / "manifest.json");
  const auto manifest = nlohmann::json::parse(in);
  std::set<std::string> files;
  for (const auto& f : manifest["files"]) {
    files.insert(f["path"].get<std::string>());
    EXPECT_TRUE(std::filesystem::exists(out / f["path"].get<std::string>()));
  }
  for (const char* f : {"truth/leader.tum", "truth/follower.tum", "truth/baseline.tum",
                        "recording/cooperative.psrec", "recording/baseline.psrec", "world.yaml",
                        "simulation.json"}) {
    EXPECT_TRUE(files.count(f)) << f;
  }
  EXPECT_EQ(manifest["seed"], 3);
  const Result eval = Pipeslam("eval --json " + (out / "truth/leader.tum").string() + " " +
                               (out / "dead_reckoning/leader.tum").string());
  ASSERT_EQ(eval.code, 0) << eval.out;
  const auto ape = nlohmann::json::parse(eval.out)["ape"];
  EXPECT_GT(ape["count"].get<int>(), 1000);
  EXPECT_GT(ape["rmse"].get<double>(), 0.0);  // dead reckoning drifts
  EXPECT_LT(ape["rmse"].get<double>(), 5.0);
  const Result self = Pipeslam("eval --json " + (out / "truth/leader.tum").string() + " " +
                               (out / "truth/leader.tum").string());
  EXPECT_EQ(nlohmann::json::parse(self.out)["ape"]["max"].get<double>(), 0.0);
  // No map in a `simulate` folder: the map view says so rather than failing.
  const Result snap = Pipeslam("snapshot " + out.string() + " --view map --size 320x180 --out " +
                               (out / "map.png").string(), true);
  EXPECT_EQ(snap.code, 0) << snap.out;
  EXPECT_TRUE(std::filesystem::exists(out / "map.png"));
  const Result replay = Pipeslam("replay " + out.string());
  EXPECT_EQ(replay.code, 0) << replay.out;
  EXPECT_NE(replay.out.find("identical"), std::string::npos);
  // The wall factor's input against the truth: the Leader's sweeps of the straights, fitted,
  // see the pipe's axis to better than the 0.5 mrad and 1 mm.
  const Result axis = Pipeslam("bench axis " + out.string() + " --json");
  ASSERT_EQ(axis.code, 0) << axis.out;
  const auto fit = nlohmann::json::parse(axis.out);
  EXPECT_GT(fit["fitted"].get<int>(), 100);
  EXPECT_LT(fit["direction_error_rad"]["yaw_rms"].get<double>(), 5e-4);
  EXPECT_LT(fit["direction_error_rad"]["pitch_rms"].get<double>(), 5e-4);
  EXPECT_LT(fit["offset_error_m"]["lateral_rms"].get<double>(), 1e-3);
  EXPECT_LT(fit["offset_error_m"]["vertical_rms"].get<double>(), 1e-3);
  // The sweeps with one of simple-pipe's two bends at the edge of their view, each way: some
  // metres of sweeps before and after each bend, taken apart from the rest.
  for (const char* side : {"ahead", "behind"}) {
    const auto& near = fit["bend_in_view"][side];
    EXPECT_GE(near["sweeps"].get<int>(), 4) << side;
    EXPECT_LT(near["sweeps"].get<int>(), fit["fitted"].get<int>() / 4) << side;
    EXPECT_GT(near["yaw_rms_rad"].get<double>(), 0.0) << side;
  }
  // Half of every sweep, those near bends too (which see the bend: no accuracy bound here).
  const Result ahead = Pipeslam("bench axis " + out.string() + " --half ahead --json");
  ASSERT_EQ(ahead.code, 0) << ahead.out;
  const auto half = nlohmann::json::parse(ahead.out);
  EXPECT_EQ(half["part"], "ahead");
  EXPECT_FALSE(half.contains("bend_in_view"));  // a whole sweep's figure
  EXPECT_GT(half["fitted"].get<int>(), 100);
  EXPECT_GT(half["fitted"].get<int>(),
            fit["fitted"].get<int>());  // a whole sweep near a bend is refused
  EXPECT_NE(Pipeslam("bench axis " + out.string() + " --half sideways").code, 0);
  // The replayed smoothing's trajectories, written for evaluation.
  const Result bench = Pipeslam("bench estimator " + out.string() + " --out " + (out / "replayed").string());
  ASSERT_EQ(bench.code, 0) << bench.out;
  EXPECT_NE(bench.out.find("leader    smoothed APE rmse"), std::string::npos) << bench.out;
  // The max beside the rmse: the accuracy bounds hold it too.
  EXPECT_NE(bench.out.find(" m, max "), std::string::npos) << bench.out;
  for (const char* robot : {"leader", "follower"}) {
    EXPECT_GT(pipeslam::ReadTum(out / "replayed" / (std::string(robot) + ".tum")).size(), 500u) << robot;
  }
  // The same replay's smoothing by Ceres instead of our block Cholesky: the same solution.
  const Result block = Pipeslam("bench estimator " + out.string() + " --json");
  const Result ceres = Pipeslam("bench estimator " + out.string() + " --full-solver ceres --json");
  ASSERT_EQ(block.code, 0) << block.out;
  ASSERT_EQ(ceres.code, 0) << ceres.out;
  const auto by_block = nlohmann::json::parse(block.out),
             by_ceres = nlohmann::json::parse(ceres.out);
  EXPECT_EQ(by_block["full_solver"], "block");
  EXPECT_EQ(by_ceres["full_solver"], "ceres");
  EXPECT_NEAR(by_block["ape_rmse_m"]["leader"].get<double>(),
              by_ceres["ape_rmse_m"]["leader"].get<double>(), 1e-6);
  EXPECT_EQ(by_block["estimator"]["final_smoothing"]["iterations"],
            by_ceres["estimator"]["final_smoothing"]["iterations"]);
  const Result nonsense = Pipeslam("bench estimator " + out.string() + " --full-solver cholmod");
  EXPECT_EQ(nonsense.code, 2) << nonsense.out;
  EXPECT_NE(nonsense.out.find("--full-solver cholmod"), std::string::npos) << nonsense.out;
  // A second run into the same folder is refused: nothing already written is lost.
  const Result again = Pipeslam("simulate --world simple-pipe --out " + out.string());
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.out.find("folder is not empty"), std::string::npos);
  std::filesystem::remove_all(out);
}

TEST(Cli, RunEstimatesMapsAndReportsInTheRoom) {
  const auto out = Temp("run_room");
  // No display: the pictures are rendered offscreen (OSMesa).
  const Result r = Pipeslam("run --world room --quiet --json --pcd --out " + out.string(), true);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto report = nlohmann::json::parse(r.out);
  // What --json prints is report.json, and it fits the report's schema.
  std::ifstream written_in(out / "report.json"),
      schema_in(std::string(PIPESLAM_WEB_DIR) + "/report.schema.json");
  EXPECT_EQ(nlohmann::json::parse(written_in), report);
  pipeslam::SchemaCheck fits;
  pipeslam::CheckAgainstSchema(nlohmann::json::parse(schema_in), report, fits);
  for (const std::string& e : fits.errors) ADD_FAILURE() << "report.json" << e;
  // The truth is written thinned (the estimates' stamps and 1 Hz), and evaluating the written
  // files pairs the same poses and gives the report's figures (to the files' micrometres).
  for (const auto& [truth, estimate, method] :
       {std::tuple{"truth/leader.tum", "cooperative/leader.tum", "cooperative_leader"},
        std::tuple{"truth/follower.tum", "cooperative/follower_online.tum",
                   "cooperative_follower_online"},
        std::tuple{"truth/baseline.tum", "baseline/robot.tum", "baseline"}}) {
    const Result e =
        Pipeslam("eval --json " + (out / truth).string() + " " + (out / estimate).string());
    ASSERT_EQ(e.code, 0) << e.out;
    const auto figures = nlohmann::json::parse(e.out);
    const auto& written = report["methods"][method];
    EXPECT_EQ(figures["ape"]["count"], written["ape"]["count"]) << estimate;
    EXPECT_EQ(figures["rpe"]["count"], written["rpe"]["count"]) << estimate;
    for (const char* k : {"rmse", "mean", "max"}) {
      EXPECT_NEAR(figures["ape"][k].get<double>(), written["ape"][k].get<double>(), 3e-6)
          << estimate << " " << k;
    }
    EXPECT_NEAR(figures["rpe"]["rmse"].get<double>(), written["rpe"]["rmse"].get<double>(), 3e-6)
        << estimate;
  }
  for (const char* m : {"cooperative", "cooperative_leader", "cooperative_follower", "baseline",
                        "cooperative_leader_online", "baseline_online"}) {
    ASSERT_TRUE(report["methods"][m].contains("ape")) << m;
    for (const char* k : {"rmse", "mean", "median", "std", "min", "max", "sse"}) {
      EXPECT_TRUE(report["methods"][m]["ape"].contains(k)) << m << " " << k;
    }
  }
  const auto& map = report["map"];
  for (const char* m : {"cooperative", "baseline"}) {
    EXPECT_GT(map[m]["points"].get<long>(), 10000) << m;
    if (std::string(m) == "cooperative") {
      EXPECT_TRUE(map[m]["octomap"].get<bool>());
      EXPECT_GT(map[m]["octomap_occupied_leaves"].get<long>(), 1000) << m;
      EXPECT_GT(map[m]["octomap_free_leaves"].get<long>(), 1000) << m;
    } else {
      EXPECT_FALSE(map[m]["octomap"].get<bool>());  // the baseline's map is points only
    }
    EXPECT_LT(map[m]["surface_rmse_m"].get<double>(), 0.2) << m;
    EXPECT_GT(map[m]["coverage"].get<double>(), 0.3) << m;
  }
  // In a room the LiDAR-only peer is well constrained: never degenerate, close to the truth.
  EXPECT_EQ(map["icp_lidar_only"]["degenerate_frames"].get<long>(), 0);
  EXPECT_LT(map["icp_lidar_only"]["ape"]["rmse"].get<double>(), 0.5);
  // The peer on its own (bench icp): the same sweeps from the same start give the run's
  // trajectory, to the TUM file's micrometres.
  const Result icp = Pipeslam("bench icp " + out.string() + " --json");
  ASSERT_EQ(icp.code, 0) << icp.out;
  const auto peer = nlohmann::json::parse(icp.out);
  EXPECT_EQ(peer["sweeps"], map["icp_lidar_only"]["frames"]);
  ASSERT_TRUE(peer["run_trajectory"]["same_count"].get<bool>()) << icp.out;
  EXPECT_LT(peer["run_trajectory"]["max_position_difference_m"].get<double>(), 1e-5);
  // The cooperative map replayed on its own (bench map) holds what the run mapped (the
  // baseline's sweeps are dropped once its map is built: TheSameRunReportsTheSameFiguresTwice).
  for (const char* m : {"cooperative"}) {
    const Result bm = Pipeslam("bench map " + out.string() + " --mission " + m + " --json");
    ASSERT_EQ(bm.code, 0) << bm.out;
    const auto bench_map = nlohmann::json::parse(bm.out);
    EXPECT_EQ(bench_map["scans"], map[m]["scans"]) << m;
    EXPECT_NEAR(bench_map["points"].get<double>(), map[m]["points"].get<double>(),
                0.001 * map[m]["points"].get<double>())
        << m;
    // Every column pose of both rebuilds placed along the robot's motion between keyframes,
    // the run's read back with the sweeps and forgotten behind them, the bench's all kept (its
    // keyframes read from the TUM file, whose stamps are rounded: a column at a keyframe's stamp
    // is the keyframe's pose, not counted, and so one rebuild may count a pose the other does not).
    EXPECT_NEAR(bench_map["poses_shaped"].get<double>(),
                map[m]["rebuild_poses_shaped"].get<double>(),
                0.001 * map[m]["rebuild_poses_shaped"].get<double>())
        << m;
    EXPECT_EQ(bench_map["poses_linear"].get<long>(), 0) << m;
  }
  for (const char* m :
       {"cooperative", "baseline"}) {  // the baseline's motion read before its spool
    EXPECT_GT(map[m]["rebuild_poses_shaped"].get<long>(), 100000) << m;
    EXPECT_EQ(map[m]["rebuild_poses_linear"].get<long>(), 0) << m;
  }
  std::ifstream in(out / "manifest.json");
  const auto manifest = nlohmann::json::parse(in);
  std::set<std::string> files;
  for (const auto& f : manifest["files"]) files.insert(f["path"].get<std::string>());
  for (const char* f : {"report.json", "cooperative/leader.tum", "cooperative/follower.tum",
                        "cooperative/leader_online.tum", "baseline/robot.tum", "map/cloud.pcd",
                        "map/cloud.ply", "map/octomap.bt", "icp/leader.tum", "images/overview.png",
                        "images/map.png", "images/ape.png", "tiles/tileset.json", "tiles/coarse.glb",
                        "live/latest.json"}) {
    EXPECT_TRUE(files.count(f)) << f;
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  }
  // With pictures the surface is kept once, as the GLB tiles: no PLY tiles listed or left.
  for (const std::string& f : files) EXPECT_NE(f.rfind("map/mesh/", 0), 0u) << f;
  EXPECT_FALSE(std::filesystem::exists(out / "map/mesh"));
  // The run's own APE picture shows its data: each method's curve (views.cpp's series colours:
  // the baseline orange, the cooperative Leader blue) has pixels inside the upper-left chart,
  // and no text runs off the picture's right or bottom edge.
  {
    const pipeslam::Image ape = pipeslam::ReadPng(out / "images" / "ape.png");
    const int colors[2][3] = {{235, 110, 60}, {70, 150, 235}};
    for (const auto& c : colors) {
      int pixels = 0;
      for (int y = ape.height * 6 / 100; y < ape.height * 47 / 100; ++y) {
        for (int x = 0; x < ape.width / 2; ++x) {
          const std::uint8_t* p = ape.Pixel(x, y);
          pixels += std::abs(p[0] - c[0]) + std::abs(p[1] - c[1]) + std::abs(p[2] - c[2]) < 40;
        }
      }
      EXPECT_GT(pixels, 300) << "colour " << c[0] << "," << c[1] << "," << c[2];
    }
    int dark_at_edges = 0;
    for (int y = 0; y < ape.height; ++y) {
      for (int x = 0; x < ape.width; ++x) {
        if (x < ape.width - 3 && y < ape.height - 3) continue;
        const std::uint8_t* p = ape.Pixel(x, y);
        dark_at_edges += p[0] < 120 && p[1] < 120 && p[2] < 120;
      }
    }
    EXPECT_EQ(dark_at_edges, 0) << "text cut off at the edge of images/ape.png";
  }
  // A frame every 30 s of mission time (227 s here): some may be skipped on a busy machine,
  // where drawing would take more than its share of the wall time, but never the first.
  const auto& live = report["timing"]["cooperative_live_frames"];
  EXPECT_GE(live["frames"].get<int>(), 1);
  EXPECT_GE(live["frames"].get<int>() + live["skipped"].get<int>(), 5);
  EXPECT_GT(report["timing"]["render"]["tiles"]["tiles"].get<int>(), 3);
  // The run's mapping share: the parts add up and stay within the run.
  const auto& run_timing = report["timing"]["run"];
  const double mapping = run_timing["mapping_s"].get<double>();
  EXPECT_NEAR(mapping, report["timing"]["cooperative"]["mapping_s"].get<double>() +
                           report["timing"]["cooperative"]["mapping_mesh_s"].get<double>() +
                           report["timing"]["baseline"]["mapping_s"].get<double>(), 1e-9);
  EXPECT_GT(mapping, 0.0);
  EXPECT_LT(mapping, run_timing["wall_time_s"].get<double>());
  EXPECT_NEAR(run_timing["mapping_share"].get<double>(), mapping / run_timing["wall_time_s"].get<double>(), 1e-12);
  // The CLI process ran this one run: its peak resident memory, more than the executable alone.
  EXPECT_GT(run_timing["process_peak_rss_mb"].get<double>(), 20.0);

  // Snapshots of the finished run, with DISPLAY unset.
  const auto png = out / "snap.png";
  Result snap = Pipeslam("snapshot " + out.string() + " --view interior --chainage 10 --size 320x200 --json --out " + png.string(), true);
  ASSERT_EQ(snap.code, 0) << snap.out;
  EXPECT_EQ(nlohmann::json::parse(snap.out)["width"], 320);
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
  snap = Pipeslam("snapshot " + out.string() + " --view ape-plot --out " + png.string(), true);
  EXPECT_EQ(snap.code, 0) << snap.out;
  // Refusals name the problem and write nothing.
  const auto none = out / "none.png";
  snap = Pipeslam("snapshot " + out.string() + " --view sideways --out " + none.string(), true);
  EXPECT_EQ(snap.code, 2);  // usage errors exit 2
  EXPECT_NE(snap.out.find("--view 'sideways'"), std::string::npos) << snap.out;
  snap = Pipeslam("snapshot " + out.string() + " --view interior --chainage 9999 --out " + none.string(), true);
  EXPECT_EQ(snap.code, 1);
  EXPECT_NE(snap.out.find("off the route"), std::string::npos) << snap.out;
  snap = Pipeslam("snapshot " + out.string() + " --size 10x10000 --out " + none.string(), true);
  EXPECT_EQ(snap.code, 2);
  EXPECT_NE(snap.out.find("--size '10x10000'"), std::string::npos) << snap.out;
  snap = Pipeslam("snapshot /nonexistent/run --out " + none.string(), true);
  EXPECT_EQ(snap.code, 1);
  EXPECT_NE(snap.out.find("/nonexistent/run: not a folder"), std::string::npos) << snap.out;
  EXPECT_FALSE(std::filesystem::exists(none));
  // `render` rewrites the standard set and keeps the manifest whole; the tiles it rewrites from
  // the tiles themselves (the run's only copy of the surface) come out byte for byte the same.
  const auto read_bytes = [](const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  };
  std::map<std::string, std::string> tiles_before;
  for (const auto& e : std::filesystem::directory_iterator(out / "tiles"))
    tiles_before[e.path().filename()] = read_bytes(e.path());
  Result render = Pipeslam("render " + out.string() + " --size 640x360", true);
  EXPECT_EQ(render.code, 0) << render.out;
  std::map<std::string, std::string> tiles_after;
  for (const auto& e : std::filesystem::directory_iterator(out / "tiles"))
    tiles_after[e.path().filename()] = read_bytes(e.path());
  EXPECT_GT(tiles_before.size(), 3u);
  EXPECT_TRUE(tiles_after == tiles_before) << "render changed the tiles it read";
  render = Pipeslam("render " + out.string() + " --no-tiles --size 640x360", true);
  EXPECT_EQ(render.code, 0) << render.out;
  std::ifstream again(out / "manifest.json");
  const auto manifest2 = nlohmann::json::parse(again);
  EXPECT_EQ(manifest2["files"].size(), manifest["files"].size());
  EXPECT_EQ(manifest2["seed"], manifest["seed"]);
  std::filesystem::remove_all(out);
}

// --mesh-ply keeps the surface's PLY tiles beside the GLB tiles, each a copy of the other.
TEST(Cli, MeshPlyKeepsThePlyTilesBesideTheGlbTiles) {
  const auto out = Temp("run_mesh_ply");
  const Result r =
      Pipeslam("run --world room --seed 3 --quiet --mesh-ply --out " + out.string(), true);
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream in(out / "map/mesh/tiles.json");
  const auto index = nlohmann::json::parse(in);
  ASSERT_GT(index["tiles"].size(), 0u);
  std::size_t ply_triangles = 0;
  for (const auto& t : index["tiles"]) {
    EXPECT_TRUE(std::filesystem::exists(out / t["file"].get<std::string>())) << t["file"];
    ply_triangles += t["triangles"].get<std::size_t>();
  }
  std::ifstream report_in(out / "report.json");
  const auto report = nlohmann::json::parse(report_in);
  EXPECT_EQ(report["timing"]["render"]["tiles"]["triangles"].get<std::size_t>(), ply_triangles);
  std::filesystem::remove_all(out);
}

// A CAD file of a known network, imported into a world, simulated in the imported mesh.
// What a run's figures are, apart from how long they took: every number but the timings.
nlohmann::json WithoutTimings(nlohmann::json j) {
  if (!j.is_object()) return j;
  nlohmann::json out = nlohmann::json::object();
  for (auto& [key, value] : j.items()) {
    const auto ends = [&](const std::string& tail) {
      return key.size() >= tail.size() &&
             key.compare(key.size() - tail.size(), tail.size(), tail) == 0;
    };
    if (key == "timing" || key == "seconds" || ends("_s") || ends("_ms")) continue;
    out[key] = WithoutTimings(value);
  }
  return out;
}

// The same run twice gives the same report, to the last digit (the covariance behind the NEES
// once summed its blocks in the order of their addresses, which changes from run to run). The
// second keeps the baseline's sweeps in its recording (--keep-sweeps); the first drops them once
// its map is built from their spool, and its map must be the same.
TEST(Cli, TheSameRunReportsTheSameFiguresTwice) {
  nlohmann::json reports[2];
  for (int k = 0; k < 2; ++k) {
    const auto out = Temp("run_twice_" + std::to_string(k));
    const Result r =
        Pipeslam("run --world room --seed 2 --no-images --quiet --json" +
                 std::string(k == 1 ? " --keep-sweeps" : "") + " --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.out;
    // Without --pcd the map is written once, as PLY; without pictures the surface mesh is its
    // PLY tiles (there are no GLB tiles to keep it).
    EXPECT_TRUE(std::filesystem::exists(out / "map/cloud.ply"));
    EXPECT_TRUE(std::filesystem::exists(out / "map/mesh/tiles.json"));
    EXPECT_FALSE(std::filesystem::exists(out / "map/cloud.pcd"));
    EXPECT_FALSE(std::filesystem::exists(out / "recording/baseline.sweeps.spool"))
        << "the spool is removed";
    const Result bm = Pipeslam("bench map " + out.string() + " --mission baseline --json", true);
    if (k == 0) {
      EXPECT_NE(bm.code, 0);
      EXPECT_NE(bm.out.find("baseline.psrec: holds no LiDAR sweeps"), std::string::npos) << bm.out;
    } else {
      ASSERT_EQ(bm.code, 0) << bm.out;
      EXPECT_EQ(nlohmann::json::parse(bm.out)["scans"],
                nlohmann::json::parse(r.out)["map"]["baseline"]["scans"]);
    }
    reports[k] = WithoutTimings(nlohmann::json::parse(r.out));
    std::filesystem::remove_all(out);
  }
  ASSERT_TRUE(reports[0]["missions"]["cooperative"].contains("online_nees"));
  const auto& leader_nees = reports[0]["missions"]["cooperative"]["online_nees"]["leader"];
  EXPECT_GE(leader_nees["effective_samples"].get<double>(), 1.0);
  EXPECT_LE(leader_nees["effective_samples"].get<double>(), leader_nees["samples"].get<double>());
  EXPECT_EQ(reports[0].dump(), reports[1].dump());
}

TEST(Cli, ImportedCadWorldIsSimulated) {
  const auto dir = Temp("import");
  std::filesystem::create_directories(dir);
  const pipeslam::World world = pipeslam::LoadWorldText(
      "format: pipeslam-world/1\nname: b\nkind: pipes\ninner_diameter_m: 0.6\nbend_radius_m: 1.2\nnodes:\n"
      "  - {id: A, type: opening, at: [0, 0, 0]}\n  - {id: K, type: bend, at: [8, 0, 0]}\n"
      "  - {id: B, type: opening, at: [8, 6, 0]}\npipes:\n  - [A, K]\n  - [K, B]\n"
      "routes:\n  - {name: main, via: [A, K, B]}\n", "bend");
  const pipeslam::TriangleMesh mesh = pipeslam::WorldGeometry::Build(world).mesh;
  WriteBinaryStl(mesh, dir / "bend.stl", 1.0);
  Result r = Pipeslam("import " + (dir / "bend.stl").string() + " --out " + (dir / "bend.yaml").string() + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["openings"], 2);
  EXPECT_EQ(summary["bends"], 1);
  EXPECT_NEAR(summary["bore_diameter_m"].get<double>(), 0.6, 0.02);
  r = Pipeslam("simulate --world " + (dir / "bend.yaml").string() + " --no-lidar --no-baseline --json --out " +
               (dir / "run").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(r.out)["missions"]["cooperative"]["status"], "completed");
  // Narrower than the robots: refused with both sizes, nothing written.
  WriteBinaryStl(mesh, dir / "small.stl", 0.35);  // a 0.21 m bore
  r = Pipeslam("import " + (dir / "small.stl").string() + " --out " + (dir / "small.yaml").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("the robots need 0.25 m"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "small.yaml"));
  std::filesystem::remove_all(dir);
}

TEST(Cli, BenchImportFindsTheGeneratedNetwork) {
  const Result r = Pipeslam("bench import --triangles 20000 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_GE(j["triangles"].get<long>(), 20000);
  EXPECT_EQ(j["found"], j["expected"]);
  EXPECT_NEAR(j["centreline_length_m"].get<double>(), j["expected_length_m"].get<double>(),
              0.01 * j["expected_length_m"].get<double>());
  EXPECT_GT(j["peak_rss_mb"].get<double>(), 0.0);
  const Result missing = Pipeslam("bench import /nonexistent/model.stl");
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.out.find("/nonexistent/model.stl: no such file"), std::string::npos) << missing.out;
}

// `run --force` over a finished folder, killed early: the old seed's report must not stay beside
// the new truth and recording, and the folder says its run was cut off.
TEST(Cli, ARunKilledEarlyOverAFinishedFolderLeavesNoStaleReport) {
  const auto dir = Temp("force");
  std::filesystem::remove_all(dir);
  Result r = Pipeslam("run --world room --seed 1 --no-images --quiet --out " + dir.string());
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_TRUE(std::filesystem::exists(dir / "report.json"));
  std::ifstream status_file(dir / "status.json");
  const std::string finished((std::istreambuf_iterator<char>(status_file)), {});
  EXPECT_NE(finished.find("\"finished\""), std::string::npos) << finished;
  // Killed (SIGKILL) 1.5 s into the new run: long before its report.
  std::system(("timeout -s KILL 1.5 " + std::string(PIPESLAM_BINARY) + " run --world room --seed 2 --no-images --quiet --force --out " +
               dir.string() + " > /dev/null 2>&1").c_str());
  EXPECT_FALSE(std::filesystem::exists(dir / "report.json"));
  EXPECT_FALSE(std::filesystem::exists(dir / "manifest.json"));
  std::ifstream again(dir / "status.json");
  const std::string cut((std::istreambuf_iterator<char>(again)), {});
  EXPECT_NE(cut.find("\"running\""), std::string::npos) << cut;
  // The next run there removes what dead writers left (their "<file>.tmp.<pid>").
  std::ofstream(dir / "recording" / "cooperative.psrec.tmp.999999999") << "half a recording";
  r = Pipeslam("simulate --world room --seed 3 --no-lidar --quiet --force --out " + dir.string());
  EXPECT_EQ(r.code, 0) << r.out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
  std::filesystem::remove_all(dir);
}

TEST(Cli, ARunThatCannotWriteSaysWhichFileAndMarksItsFolderFailed) {
  // A full disk, reproduced by a file-size limit of 1 MB (both room recordings are larger): the
  // write fails with EFBIG rather than SIGXFSZ killing the run.
  const auto dir = Temp("full");
  const Result r = Pipeslam("run --world room --seed 1 --no-images --quiet --out " + dir.string(),
                            false, "prlimit --fsize=1000000 ");
  EXPECT_EQ(r.code, 1) << r.out;
  // The two missions record side by side: whichever recording reaches the limit first is named
  // (the baseline's sweeps go to a spool of their own, which may be the one).
  bool named = false;
  for (const char* file : {"cooperative.psrec", "baseline.psrec", "baseline.sweeps.spool"}) {
    named = named ||
            r.out.find((dir / "recording" / file).string() + ": write failed") != std::string::npos;
  }
  EXPECT_TRUE(named) << r.out;
  std::ifstream status_file(dir / "status.json");
  const std::string status((std::istreambuf_iterator<char>(status_file)), {});
  EXPECT_NE(status.find("\"failed\""), std::string::npos) << status;
  EXPECT_FALSE(std::filesystem::exists(dir / "report.json"));
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
  std::filesystem::remove_all(dir);
}

// Seeds' online NEES pooled: the mean over all their samples, against the interval their
// draws together give. Two runs written by hand: 100 samples at 2.0 (2 draws a direction) and
// 300 at 0.5 (6 draws): 0.875 over 8 draws a direction, 24 degrees of freedom.
TEST(Cli, BenchNeesPoolsTheRunsDraws) {
  const auto dir = Temp("nees");
  const auto write = [&](const std::string& name, const nlohmann::json& leader) {
    std::filesystem::create_directories(dir / name);
    std::ofstream(dir / name / "report.json") << nlohmann::json{
        {"missions",
         {{"cooperative", {{"status", "complete"}, {"online_nees", {{"leader", leader}}}}}}}};
  };
  const auto nees = [](double mean, int samples, double draws) {
    const nlohmann::json axis = {{"nees", mean}, {"rms_error_m", 1.0}, {"rms_sigma_m", 1.0}};
    return nlohmann::json{{"samples", samples},
                          {"mean", mean},
                          {"median", mean},
                          {"effective_samples", draws},
                          {"consistent_interval", {0.1, 3.0}},
                          {"by_direction", {{"along", axis}, {"across", axis}, {"up", axis}}}};
  };
  write("a", nees(2.0, 100, 2.0));
  write("b", nees(0.5, 300, 6.0));
  const Result r =
      Pipeslam("bench nees " + (dir / "a").string() + " " + (dir / "b").string() + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto pooled = nlohmann::json::parse(r.out)["pooled"]["leader"];
  EXPECT_DOUBLE_EQ(pooled["mean"].get<double>(), 0.875);
  EXPECT_EQ(pooled["samples"].get<int>(), 400);
  EXPECT_DOUBLE_EQ(pooled["effective_samples"].get<double>(), 8.0);
  // chi-square(24): 12.401 and 39.364 at 2.5 % and 97.5 %.
  EXPECT_NEAR(pooled["consistent_interval"][0].get<double>(), 12.401 / 24, 2e-3);
  EXPECT_NEAR(pooled["consistent_interval"][1].get<double>(), 39.364 / 24, 2e-3);
  EXPECT_TRUE(pooled["consistent"].get<bool>());
  EXPECT_DOUBLE_EQ(pooled["by_direction"]["up"].get<double>(), 0.875);
  // A folder without a report, and a report from before the effective samples.
  const Result missing = Pipeslam("bench nees " + (dir / "none").string());
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.out.find("none/report.json: cannot be read"), std::string::npos) << missing.out;
  nlohmann::json old = nees(1.0, 10, 1.0);
  old.erase("effective_samples");
  old.erase("consistent_interval");
  write("old", old);
  const Result before = Pipeslam("bench nees " + (dir / "old").string());
  EXPECT_NE(before.code, 0);
  EXPECT_NE(before.out.find("has no effective samples"), std::string::npos) << before.out;
  EXPECT_NE(Pipeslam("bench nees").code, 0);
  std::filesystem::remove_all(dir);
}

TEST(Cli, BadInputsGetClearMessages) {
  const auto dir = Temp("bad");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "broken.yaml") << "format: pipeslam-world/1\nname: x\nkind: pipes\nnodes: [\n";
  Result r = Pipeslam("simulate --world " + (dir / "broken.yaml").string() + " --out " + (dir / "o").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("broken.yaml:"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "o"));
  r = Pipeslam("simulate --world atlantis --out " + (dir / "o").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("atlantis: no such world"), std::string::npos);
  r = Pipeslam("simulate --world room --seed -4 --out " + (dir / "o").string());
  EXPECT_EQ(r.code, 2);  // a usage error, as the README documents
  EXPECT_NE(r.out.find("--seed must be a non-negative whole number"), std::string::npos);
  r = Pipeslam("simulate --world room");
  EXPECT_NE(r.out.find("--out DIR is required"), std::string::npos);
  EXPECT_EQ(r.code, 2);
  r = Pipeslam("run --world room --frobnicate --out " + (dir / "o").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("unknown option --frobnicate"), std::string::npos) << r.out;
  std::ofstream(dir / "bad.tum") << "0 1 2 3 0 0 0 1\n1 1 2\n";
  r = Pipeslam("eval " + (dir / "bad.tum").string() + " " + (dir / "bad.tum").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("bad.tum:2: expected 8 numbers"), std::string::npos) << r.out;
  r = Pipeslam("replay " + dir.string());
  EXPECT_EQ(r.code, 1);
  std::ofstream(dir / "junk.stl") << "";
  r = Pipeslam("import " + (dir / "junk.stl").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("junk.stl: empty file"), std::string::npos) << r.out;
  r = Pipeslam("import " + (dir / "junk.stl").string() + " --unit furlong");
  EXPECT_NE(r.out.find("--unit 'furlong'"), std::string::npos) << r.out;
  // A face index out of range segfaulted inside assimp (exit 139): now refused before assimp
  // (the isolation itself: ServeImport.AnImporterThatCrashesOrHangsIsContained).
  std::ofstream(dir / "crash.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                      "property float y\nproperty float z\nelement face 1\n"
                                      "property list uchar int vertex_indices\nend_header\n"
                                      "0 0 0\n1 0 0\n0 1 0\n3 0 1 99999\n";
  r = Pipeslam("import " + (dir / "crash.ply").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("crash.ply: PLY face 0 names vertex 99999 of 3"), std::string::npos) << r.out;
  std::filesystem::remove_all(dir);
}

}  // namespace
