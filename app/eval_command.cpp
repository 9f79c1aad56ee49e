#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_args.h"
#include "commands.h"
#include "estimator_report.h"
#include "eval/trajectory_metrics.h"
#include "eval/tum_io.h"

namespace pipeslam {

int EvalCommand(const std::vector<std::string>& args) {
  const CliArgs cli("eval", args, {"delta", "max-diff"}, {"align", "scale", "json"});
  if (cli.Positional().size() != 2) cli.Fail("needs REF.tum and EST.tum");
  const auto reference = ReadTum(cli.Positional()[0]);
  const auto estimate = ReadTum(cli.Positional()[1]);
  if (reference.empty()) cli.Fail(cli.Positional()[0] + ": no poses");
  if (estimate.empty()) cli.Fail(cli.Positional()[1] + ": no poses");
  const double max_diff = cli.DoubleValue("max-diff", 0.01);
  const double delta = cli.DoubleValue("delta", 1.0);
  if (delta <= 0.0) cli.Fail("--delta must be > 0");
  if (cli.Flag("scale") && !cli.Flag("align")) cli.Fail("--scale needs --align (Sim(3) alignment)");
  const Alignment alignment = !cli.Flag("align") ? Alignment::kNone
                              : cli.Flag("scale") ? Alignment::kSim3
                                                  : Alignment::kSE3;
  ApeResult ape;
  try {
    ape = ComputeApe(reference, estimate, alignment, max_diff);
  } catch (const std::invalid_argument& e) {
    cli.Fail(e.what());
  }
  const RpeResult rpe = ComputeRpe(reference, estimate, delta, max_diff);
  const nlohmann::json report = {
      {"reference", cli.Positional()[0]},
      {"estimate", cli.Positional()[1]},
      {"alignment", alignment == Alignment::kNone ? "none" : alignment == Alignment::kSE3 ? "se3" : "sim3"},
      {"scale", ape.alignment.scale},
      {"ape", StatisticsJson(ape.stats)},
      {"rpe", StatisticsJson(rpe.stats)},
      {"rpe_delta_m", delta},
      {"warning", ape.warning}};
  if (cli.Flag("json")) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  if (!ape.warning.empty()) std::fprintf(stderr, "warning: %s\n", ape.warning.c_str());
  std::printf("APE w.r.t. translation part (m), %zu matched poses, alignment %s\n",
              ape.stats.count, report["alignment"].get<std::string>().c_str());
  const auto row = [](const char* name, const ErrorStatistics& s) {
    std::printf("%-6s rmse %.4f  mean %.4f  median %.4f  std %.4f  min %.4f  max %.4f  sse %.4f\n",
                name, s.rmse, s.mean, s.median, s.std, s.min, s.max, s.sse);
  };
  row("APE", ape.stats);
  std::printf("RPE w.r.t. translation part (m) per %.3g m of reference path, %zu pairs\n", delta,
              rpe.stats.count);
  row("RPE", rpe.stats);
  return 0;
}

}  // namespace pipeslam
