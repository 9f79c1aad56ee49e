// pipeslam: cooperative localization and mapping of two robots in buried pipes.
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include <filesystem>

#include "cad_worker.h"
#include "cli_args.h"
#include "commands.h"
#include "version.h"

namespace {

// clang-format off: one source line per line of the help text.
const char* kUsage =
    "usage: pipeslam <command> [options]\n"
    "\n"
    "commands:\n"
    "  worlds [--json]                 list the built-in worlds and their figures\n"
    "  simulate --world W --out DIR    simulate the cooperative creep mission and the baseline,\n"
    "           [--seed N] [--no-lidar] [--no-baseline] [--force] [--quiet] [--json]\n"
    "                                  write ground truth (TUM), the recording and the\n"
    "                                  controllers' dead-reckoning estimate to DIR\n"
    "  run --world W --out DIR [--seed N] [--no-lidar] [--no-images] [--ablation] [--pcd]\n"
    "      [--keep-sweeps] [--mesh-ply] [--force] [--quiet] [--json]\n"
    "                                  simulate both missions with the factor-graph estimator in\n"
    "                                  the loop; write estimates (TUM), the Leader's map (PLY,\n"
    "                                  OctoMap .bt, surface mesh tiles), the LiDAR-only ICP\n"
    "                                  peer's trajectory, and report.json (APE, RPE, map quality)\n"
    "  replay DIR [--json]             replay the recordings of a `simulate` folder into the\n"
    "                                  engine (no simulator) and compare with the live run's\n"
    "                                  dead-reckoning estimate\n"
    "  eval REF.tum EST.tum [--align] [--scale] [--delta M] [--max-diff S] [--json]\n"
    "                                  APE and RPE (translation part) as evo_ape/evo_rpe compute\n"
    "                                  them: nearest stamps within 0.01 s, optional SE(3)/Sim(3)\n"
    "                                  Umeyama alignment, rmse mean median std min max sse\n"
    "  bench sim [--world W] [--seed N] [--no-lidar] [--json]\n"
    "                                  time a whole mission (no disk output)\n"
    "  bench raycast [--world W] [--sweeps N] [--json]\n"
    "                                  LiDAR ray-casting throughput on one core\n"
    "  bench estimator DIR [--mission cooperative|baseline] [--full-solver block|ceres]\n"
    "                  [--out DIR2] [--json]\n"
    "                                  replay DIR's recording of that mission into the factor\n"
    "                                  graph: online window per keyframe (median, p99), full "
    "smoothing\n"
    "                                  (its linear solves by our block Cholesky, or Ceres');\n"
    "                                  --out writes the smoothed trajectories (TUM) to DIR2\n"
    "  bench axis DIR [--half ahead|behind] [--json]\n"
    "                                  the Leader's sweeps of a run fitted as the wall factor "
    "fits\n"
    "                                  them, against the pipe's true axis (bias, rms, worst;\n"
    "                                  the refused sweeps counted by reason; the whole sweeps\n"
    "                                  with a bend of the route in view apart); --half fits\n"
    "                                  only the wall ahead of or behind the sensor\n"
    "  bench icp DIR [--json]          the LiDAR-only ICP peer on a run's Leader sweeps, alone,\n"
    "                                  against the run's own icp/leader.tum\n"
    "  bench nees DIR... [--json]      the online NEES of runs (seeds) pooled: each run's mean "
    "and\n"
    "                                  its worth in independent draws, the pooled mean against\n"
    "                                  where a consistent estimator's would fall (95 %)\n"
    "  bench render DIR [--json]       overview at 1920x1080 and the GLB tiles of a run folder\n"
    "  bench map DIR [--mission cooperative|baseline] [--between-keyframes shaped|linear]\n"
    "            [--json]              the mapped robot's map of a run (from run, with LiDAR)\n"
    "                                  replayed from its recording: online map, rebuild, mesh,\n"
    "                                  quality (the baseline's: a run with --keep-sweeps);\n"
    "                                  the rebuild's poses between keyframes along the robot's\n"
    "                                  motion as a run places them (shaped) or linear in time\n"
    "  bench import [FILE] [--triangles N] [--json]\n"
    "                                  CAD import time and memory; without FILE, a generated\n"
    "                                  simple-pipe mesh of N (1 000 000) triangles\n"
    "  snapshot DIR --view V --out FILE.png [--chainage M] [--size WxH] [--color C] [--json]\n"
    "                                  render one view of a run folder offscreen (no display):\n"
    "                                  V = overview, interior (at chainage M), map, ape-plot,\n"
    "                                  unrolled (the wall from chainage M over 100 m);\n"
    "                                  C = auto, height, error (distance to the true wall),\n"
    "                                  pipe (off the pipe fitted to the map: the interior's auto)\n"
    "  render DIR [--size WxH] [--no-tiles] [--json]\n"
    "                                  rewrite a run's images/ and tiles/ (GLB + tileset.json)\n"
    "  serve [--host H] [--port P] [--runs DIR] [--worlds DIR] [--token-file F | --token T]\n"
    "        [--workers N] [--web DIR]\n"
    "                                  the operator's browser app and HTTP API on 127.0.0.1:8080\n"
    "                                  (another host needs a token: --token-file F, "
    "PIPESLAM_TOKEN,\n"
    "                                  or --token T, visible in the process list); runs in DIR "
    "(default runs),\n"
    "                                  CAD models uploaded as worlds in --worlds (default: worlds\n"
    "                                  beside the runs folder)\n"
    "  import FILE [--out WORLD.yaml] [--name N] [--unit m|mm|cm|inch|ft] [--up z|y] [--json]\n"
    "                                  read a CAD mesh (STL, OBJ, DAE, glTF, PLY, ...), extract "
    "its\n"
    "                                  network (openings, junctions, bends, centreline, inner "
    "size\n"
    "                                  and profile) and write a world that simulates in that mesh\n"
    "  version                         print the version\n"
    "\n"
    "W is a built-in world (room, simple-pipe, kunming) or a path to a world YAML file.\n"
    "`run` also writes images/, live/ and tiles/ (skip with --no-images); --ablation replays the\n"
    "cooperative recording without the wall factor, with and without the exit's GPS fixes;\n"
    "--pcd also writes the map as map/cloud.pcd (map/cloud.ply, always written,\n"
    "has the same points); --keep-sweeps keeps the baseline's LiDAR sweeps in its recording\n"
    "(by default they serve its map only and are dropped once it is built). The surface mesh\n"
    "is kept once: as the GLB tiles in tiles/ when the pictures are written (--mesh-ply keeps\n"
    "map/mesh/tile_*.ply as well), as map/mesh/tile_*.ply with --no-images.\n"
    "Noise: a world file's `noise:` key picks datasheet (default), paper or stress.\n"
    "Not built yet: import of tall non-circular profiles is unreliable.\n";
// clang-format on

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::fputs(kUsage, args.empty() ? stderr : stdout);
    return args.empty() ? 2 : 0;
  }
  const std::string command = args[0];
  args.erase(args.begin());
  for (const auto& a : args) {
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
  }
  // Past a file-size limit (ulimit -f) a write fails with EFBIG, reported as any failed write
  // is (naming the file, the run folder marked failed), rather than SIGXFSZ killing the process.
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    // Models are read in a child process (a model that crashes assimp takes only the child):
    // pipeslam-cad-worker beside this program, or this program again (`__cad-worker`).
    if (command == "__cad-worker") return pipeslam::CadWorkerCommand(args);
    std::error_code ec;
    const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
    const std::filesystem::path program = ec ? std::filesystem::path(argv[0]) : self;
    const auto worker = program.parent_path() / "pipeslam-cad-worker";
    pipeslam::UseCadWorker(std::filesystem::exists(worker, ec) ? worker : program);
    if (command == "worlds") return pipeslam::WorldsCommand(args);
    if (command == "simulate") return pipeslam::SimulateCommand(args);
    if (command == "replay") return pipeslam::ReplayCommand(args);
    if (command == "bench") return pipeslam::BenchCommand(args);
    if (command == "eval") return pipeslam::EvalCommand(args);
    if (command == "run") return pipeslam::RunCommand(args);
    if (command == "snapshot") return pipeslam::SnapshotCommand(args);
    if (command == "render") return pipeslam::RenderCommand(args);
    if (command == "serve") return pipeslam::ServeCommand(args);
    if (command == "import") return pipeslam::ImportCommand(args);
    if (command == "version" || command == "--version") {
      std::printf("pipeslam %s\n", pipeslam::kPipeslamVersion);
      return 0;
    }
    std::fprintf(stderr, "pipeslam: unknown command '%s'\n\n%s", command.c_str(), kUsage);
    return 2;
  } catch (const pipeslam::UsageError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
