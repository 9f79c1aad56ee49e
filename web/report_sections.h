// report.json's figures as C++ types, each with the JSON it is written as and read back from.
// The writers (run_job, the estimator and map reports, the verdict) fill these types and write
// them with ToJson; the readers (the terminal's tables, the benchmark, the verdict, the run
// index) read a report with ReadReportFigures instead of indexing the JSON by key. It sits in
// web/ beside report.schema.json, which describes the same keys. ReportSchema.* checks that the
// writers and the schema agree, and that every section reads back as it was written.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "eval/map_quality.h"
#include "eval/trajectory_metrics.h"

namespace pipeslam {

// An error statistic with evo's keys ("rmse", "mean", ... "sse", and "count" unless left out:
// the ICP peer's APE has no count).
nlohmann::json StatisticsJson(const ErrorStatistics& s, bool with_count = true);

// Where the mean of nu / 3 independent NEES values (each chi-square with 3 degrees of freedom,
// over 3) falls for a consistent estimator: chi-square(nu) / nu, its two-sided 95 % interval
// by Wilson and Hilferty's cube-root approximation.
std::pair<double, double> ConsistentNeesInterval(double degrees_of_freedom);

// The online window's NEES for one robot (report.json's "online_nees"): position only,
// e^T P^-1 e / 3, overall and per body direction. samples 0: nothing else is written.
struct NeesSummary {
  struct Direction {
    double nees = 0.0, rms_error_m = 0.0, rms_sigma_m = 0.0;
  };
  std::size_t samples = 0;
  double mean = 0.0, median = 0.0;
  Direction along, across, up;
  // The samples' worth in independent draws a direction (errors held over kilometres are few).
  // 0: not given (reports written before stop 44).
  double effective_samples = 0.0;
  // Where a consistent estimator's mean NEES would fall with that many draws (95 %).
  std::pair<double, double> ConsistentInterval() const {
    return ConsistentNeesInterval(3.0 * effective_samples);
  }
};
nlohmann::json ToJson(const NeesSummary& n);
// "1.95 (median 1.70, 296 samples, 1.3 draws a direction: consistent in 0.11-2.78; along 0.60,
// across 0.25, up 5.12)", as the terminal tables print it.
std::string NeesFigures(const NeesSummary& n);

// A map's figures against the true surface ("map.<mission>" without its files and timings):
// globally, and with each tile aligned to the truth ("local").
nlohmann::json ToJson(const MapQuality& q);  // the global keys, "surface_rmse_m" ... "coverage"
nlohmann::json ToJson(const LocalMapQuality& q);
struct MapFigures {
  std::size_t points = 0;  // the map's points ("points")
  MapQuality global;
  std::optional<LocalMapQuality> local;
};
MapFigures MapFromJson(const nlohmann::json& j);

// The LiDAR-only ICP peer ("map.icp_lidar_only").
struct IcpPeerFigures {
  std::size_t frames = 0;
  ErrorStatistics ape;  // without a count
  long degenerate_frames = 0;
  double iterations_mean = 0.0, degenerate_threshold = 0.0, translation_eigen_min_median = 0.0;
  std::size_t straight_frames = 0;
  double straight_translation_eigen_min_median = 0.0, straight_information_along_axis_median = 0.0;
  double wall_time_s = 0.0;
};
nlohmann::json ToJson(const IcpPeerFigures& f);

// The run's own timing ("timing.run").
struct RunTimingFigures {
  double wall_time_s = 0.0, mapping_s = 0.0, mapping_share = 0.0;
  std::optional<double> process_peak_rss_mb, icp_peer_s;
};
nlohmann::json ToJson(const RunTimingFigures& t);

// The quality verdict ("verdict"): each check's figure against its limit.
struct QualityCheck {
  std::string check;
  double value = 0.0, limit = 0.0;
  std::string unit;     // "yes/no": value 1 is yes; "": a count
  bool at_most = true;  // the value must not exceed the limit; otherwise it must reach it
  bool pass = false;
};
struct Verdict {
  bool pass = false;
  int failed = 0;
  std::vector<QualityCheck> checks;
};
nlohmann::json ToJson(const Verdict& v);

// What the verdict needs of a mission ("missions.<mission>").
struct MissionOutcome {
  std::string status;
  std::optional<bool> exit_without_fix;
  std::optional<long> failed_solves;  // "estimator.failed_solves"
};

// The figures of a whole report that its readers use. A section the report does not hold (no
// LiDAR: no map; a method whose trajectories could not be compared: no APE) is absent here too.
struct ReportFigures {
  std::map<std::string, ErrorStatistics> ape;                              // "methods.<method>.ape"
  std::map<std::string, std::map<std::string, ErrorStatistics>> ablation;  // variant, robot
  std::map<std::string, NeesSummary> online_nees;  // "missions.cooperative.online_nees", by robot
  std::map<std::string, MissionOutcome> missions;
  std::map<std::string, MapFigures> maps;  // "map.cooperative", "map.baseline"
  std::optional<IcpPeerFigures> icp_peer;
  std::optional<RunTimingFigures> run_timing;
  std::optional<Verdict> verdict;
};

// Throws std::invalid_argument naming the key when a section the report holds lacks one of its
// figures or holds one of the wrong type.
ReportFigures ReadReportFigures(const nlohmann::json& report);

}  // namespace pipeslam
