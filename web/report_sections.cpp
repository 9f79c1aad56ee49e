#include "report_sections.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace pipeslam {
namespace {

// A figure of the section at `where`: throws naming the key when it is missing or mistyped.
template <typename T>
T Figure(const nlohmann::json& j, const char* key, const std::string& where) {
  const std::string name = where.empty() ? std::string(key) : where + "." + key;
  if (!j.is_object() || !j.contains(key)) {
    throw std::invalid_argument("report: \"" + name + "\" is missing");
  }
  const nlohmann::json& v = j[key];
  const bool fits = std::is_same_v<T, bool>          ? v.is_boolean()
                    : std::is_same_v<T, std::string> ? v.is_string()
                    : std::is_floating_point_v<T>    ? v.is_number()
                    : std::is_unsigned_v<T>          ? v.is_number_unsigned() ||
                                                  (v.is_number_integer() && v.get<long long>() >= 0)
                                            : v.is_number_integer();
  if (!fits)
    throw std::invalid_argument("report: \"" + name + "\" is not of its type (" + v.dump() + ")");
  return v.get<T>();
}

const nlohmann::json* Section(const nlohmann::json& j, const char* key) {
  return j.is_object() && j.contains(key) ? &j[key] : nullptr;
}

ErrorStatistics StatisticsAt(const nlohmann::json& j, const std::string& where, bool with_count) {
  ErrorStatistics s;
  s.rmse = Figure<double>(j, "rmse", where);
  s.mean = Figure<double>(j, "mean", where);
  s.median = Figure<double>(j, "median", where);
  s.std = Figure<double>(j, "std", where);
  s.min = Figure<double>(j, "min", where);
  s.max = Figure<double>(j, "max", where);
  s.sse = Figure<double>(j, "sse", where);
  if (with_count) s.count = Figure<std::size_t>(j, "count", where);
  return s;
}

NeesSummary NeesAt(const nlohmann::json& j, const std::string& where) {
  NeesSummary n;
  n.samples = Figure<std::size_t>(j, "samples", where);
  if (n.samples == 0) return n;
  n.mean = Figure<double>(j, "mean", where);
  n.median = Figure<double>(j, "median", where);
  // (Its "consistent_interval" follows from it.)
  if (j.contains("effective_samples"))
    n.effective_samples = Figure<double>(j, "effective_samples", where);
  const nlohmann::json* by = Section(j, "by_direction");
  if (by == nullptr)
    throw std::invalid_argument("report: \"" + where + ".by_direction\" is missing");
  for (auto [name, d] : {std::pair{"along", &n.along}, {"across", &n.across}, {"up", &n.up}}) {
    const std::string at = where + ".by_direction." + name;
    const nlohmann::json* dj = Section(*by, name);
    if (dj == nullptr) throw std::invalid_argument("report: \"" + at + "\" is missing");
    d->nees = Figure<double>(*dj, "nees", at);
    d->rms_error_m = Figure<double>(*dj, "rms_error_m", at);
    d->rms_sigma_m = Figure<double>(*dj, "rms_sigma_m", at);
  }
  return n;
}

LocalMapQuality LocalAt(const nlohmann::json& j, const std::string& where) {
  LocalMapQuality q;
  q.tile_m = Figure<double>(j, "tile_m", where);
  q.tiles = Figure<std::size_t>(j, "tiles", where);
  q.aligned_tiles = Figure<std::size_t>(j, "aligned_tiles", where);
  q.measured_points = Figure<std::size_t>(j, "measured_points", where);
  q.rmse_m = Figure<double>(j, "surface_rmse_m", where);
  q.p95_m = Figure<double>(j, "surface_p95_m", where);
  q.ghosting = Figure<double>(j, "ghosting", where);
  q.coverage = Figure<double>(j, "coverage", where);
  q.correction_median_m = Figure<double>(j, "tile_correction_median_m", where);
  q.correction_max_m = Figure<double>(j, "tile_correction_max_m", where);
  // Reports before stop 38 have no list of the worst tiles.
  if (const nlohmann::json* worst = Section(j, "worst_tiles")) {
    if (!worst->is_array())
      throw std::invalid_argument("report: \"" + where + ".worst_tiles\" is not a list");
    for (std::size_t i = 0; i < worst->size(); ++i) {
      const nlohmann::json& w = (*worst)[i];
      const std::string at = where + ".worst_tiles[" + std::to_string(i) + "]";
      const auto numbers = [&](const char* key, std::size_t count) {
        const nlohmann::json* v = Section(w, key);
        if (v == nullptr || !v->is_array() || v->size() != count ||
            !std::all_of(v->begin(), v->end(),
                         [](const nlohmann::json& x) { return x.is_number(); })) {
          throw std::invalid_argument("report: \"" + at + "." + key + "\" is not " +
                                      std::to_string(count) + " numbers");
        }
        return *v;
      };
      LocalMapTile t;
      const nlohmann::json chainage = numbers("chainage_m", 2), centre = numbers("centre", 3);
      t.chainage_from_m = chainage[0].get<double>();
      t.chainage_to_m = chainage[1].get<double>();
      t.centre = {centre[0].get<double>(), centre[1].get<double>(), centre[2].get<double>()};
      t.share = Figure<double>(w, "share", at);
      t.measured_points = Figure<std::size_t>(w, "measured_points", at);
      t.ghost_points = Figure<std::size_t>(w, "ghost_points", at);
      t.wall_samples = Figure<std::size_t>(w, "wall_samples", at);
      t.covered_samples = Figure<std::size_t>(w, "covered_samples", at);
      t.aligned = Figure<bool>(w, "aligned", at);
      t.correction_m = Figure<double>(w, "correction_m", at);
      q.worst.push_back(t);
    }
  }
  return q;
}

MapFigures MapAt(const nlohmann::json& j, const std::string& where) {
  MapFigures m;
  m.points = Figure<std::size_t>(j, "points", where);
  MapQuality& q = m.global;
  q.points = m.points;
  q.rmse_m = Figure<double>(j, "surface_rmse_m", where);
  q.mean_m = Figure<double>(j, "surface_mean_m", where);
  q.p95_m = Figure<double>(j, "surface_p95_m", where);
  q.max_m = Figure<double>(j, "surface_max_m", where);
  q.ghost_threshold_m = Figure<double>(j, "ghost_threshold_m", where);
  q.ghosting = Figure<double>(j, "ghosting", where);
  q.wall_samples = Figure<std::size_t>(j, "wall_samples", where);
  // Reports written before the far points were counted lack them: every distance was exact.
  if (j.contains("far_points")) {
    q.far_points = Figure<std::size_t>(j, "far_points", where);
    q.far_points_measured = Figure<std::size_t>(j, "far_points_measured", where);
  }
  q.coverage = Figure<double>(j, "coverage", where);
  if (const nlohmann::json* local = Section(j, "local"))
    m.local = LocalAt(*local, where + ".local");
  return m;
}

IcpPeerFigures IcpPeerAt(const nlohmann::json& j, const std::string& where) {
  IcpPeerFigures f;
  f.frames = Figure<std::size_t>(j, "frames", where);
  const nlohmann::json* ape = Section(j, "ape");
  if (ape == nullptr) throw std::invalid_argument("report: \"" + where + ".ape\" is missing");
  f.ape = StatisticsAt(*ape, where + ".ape", false);
  f.degenerate_frames = Figure<long>(j, "degenerate_frames", where);
  f.iterations_mean = Figure<double>(j, "iterations_mean", where);
  f.degenerate_threshold = Figure<double>(j, "degenerate_threshold", where);
  f.translation_eigen_min_median = Figure<double>(j, "translation_eigen_min_median", where);
  f.straight_frames = Figure<std::size_t>(j, "straight_frames", where);
  f.straight_translation_eigen_min_median =
      Figure<double>(j, "straight_translation_eigen_min_median", where);
  f.straight_information_along_axis_median =
      Figure<double>(j, "straight_information_along_axis_median", where);
  f.wall_time_s = Figure<double>(j, "wall_time_s", where);
  return f;
}

RunTimingFigures RunTimingAt(const nlohmann::json& j, const std::string& where) {
  RunTimingFigures t;
  t.wall_time_s = Figure<double>(j, "wall_time_s", where);
  t.mapping_s = Figure<double>(j, "mapping_s", where);
  t.mapping_share = Figure<double>(j, "mapping_share", where);
  if (j.contains("process_peak_rss_mb"))
    t.process_peak_rss_mb = Figure<double>(j, "process_peak_rss_mb", where);
  if (j.contains("icp_peer_s")) t.icp_peer_s = Figure<double>(j, "icp_peer_s", where);
  return t;
}

Verdict VerdictAt(const nlohmann::json& j, const std::string& where) {
  Verdict v;
  v.pass = Figure<bool>(j, "pass", where);
  v.failed = Figure<int>(j, "failed", where);
  const nlohmann::json* checks = Section(j, "checks");
  if (checks == nullptr || !checks->is_array()) {
    throw std::invalid_argument("report: \"" + where + ".checks\" is missing or not a list");
  }
  for (std::size_t i = 0; i < checks->size(); ++i) {
    const nlohmann::json& c = (*checks)[i];
    const std::string at = where + ".checks[" + std::to_string(i) + "]";
    v.checks.push_back({Figure<std::string>(c, "check", at), Figure<double>(c, "value", at),
                        Figure<double>(c, "limit", at), Figure<std::string>(c, "unit", at),
                        Figure<bool>(c, "at_most", at), Figure<bool>(c, "pass", at)});
  }
  return v;
}

MissionOutcome MissionAt(const nlohmann::json& j, const std::string& where) {
  MissionOutcome m;
  m.status = Figure<std::string>(j, "status", where);
  if (j.contains("exit_without_fix"))
    m.exit_without_fix = Figure<bool>(j, "exit_without_fix", where);
  if (const nlohmann::json* e = Section(j, "estimator")) {
    m.failed_solves = Figure<long>(*e, "failed_solves", where + ".estimator");
  }
  return m;
}

}  // namespace

nlohmann::json StatisticsJson(const ErrorStatistics& s, bool with_count) {
  nlohmann::json j = {{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"std", s.std},
                      {"min", s.min},   {"max", s.max},   {"sse", s.sse}};
  if (with_count) j["count"] = s.count;
  return j;
}

std::pair<double, double> ConsistentNeesInterval(double nu) {
  if (!(nu > 0.0)) return {0.0, 0.0};
  const double a = 2.0 / (9.0 * nu), z = 1.959964;
  const auto quantile = [&](double zp) {
    return std::pow(std::max(0.0, 1.0 - a + zp * std::sqrt(a)), 3);
  };
  return {quantile(-z), quantile(z)};
}

std::string NeesFigures(const NeesSummary& n) {
  const auto [lo, hi] = n.ConsistentInterval();
  char text[256];
  std::snprintf(text, sizeof(text),
                "%.2f (median %.2f, %zu samples, %.1f draws a direction: consistent in %.2f-%.2f; "
                "along %.2f, across %.2f, up %.2f)",
                n.mean, n.median, n.samples, n.effective_samples, lo, hi, n.along.nees,
                n.across.nees, n.up.nees);
  return text;
}

nlohmann::json ToJson(const NeesSummary& n) {
  if (n.samples == 0) return {{"samples", 0}};
  nlohmann::json out = {{"samples", n.samples}, {"mean", n.mean}, {"median", n.median}};
  if (n.effective_samples > 0.0) {
    const auto [lo, hi] = n.ConsistentInterval();
    out["effective_samples"] = n.effective_samples;
    out["consistent_interval"] = {lo, hi};
  }
  for (auto [name, d] : {std::pair{"along", &n.along}, {"across", &n.across}, {"up", &n.up}}) {
    out["by_direction"][name] = {
        {"nees", d->nees}, {"rms_error_m", d->rms_error_m}, {"rms_sigma_m", d->rms_sigma_m}};
  }
  return out;
}

namespace {

// The four figures a map has both globally and locally.
nlohmann::json SurfaceFiguresJson(double rmse_m, double p95_m, double ghosting, double coverage) {
  return {{"surface_rmse_m", rmse_m},
          {"surface_p95_m", p95_m},
          {"ghosting", ghosting},
          {"coverage", coverage}};
}

}  // namespace

nlohmann::json ToJson(const MapQuality& q) {
  nlohmann::json j = SurfaceFiguresJson(q.rmse_m, q.p95_m, q.ghosting, q.coverage);
  j.update({{"surface_mean_m", q.mean_m},
            {"surface_max_m", q.max_m},
            {"ghost_threshold_m", q.ghost_threshold_m},
            {"wall_samples", q.wall_samples},
            {"far_points", q.far_points},
            {"far_points_measured", q.far_points_measured}});
  return j;
}

nlohmann::json ToJson(const LocalMapQuality& q) {
  nlohmann::json j = SurfaceFiguresJson(q.rmse_m, q.p95_m, q.ghosting, q.coverage);
  j.update({{"tile_m", q.tile_m},
            {"tiles", q.tiles},
            {"aligned_tiles", q.aligned_tiles},
            {"measured_points", q.measured_points},
            {"tile_correction_median_m", q.correction_median_m},
            {"tile_correction_max_m", q.correction_max_m}});
  nlohmann::json worst = nlohmann::json::array();
  for (const LocalMapTile& t : q.worst) {
    worst.push_back({{"chainage_m", {t.chainage_from_m, t.chainage_to_m}},
                     {"centre", {t.centre.x(), t.centre.y(), t.centre.z()}},
                     {"share", t.share},
                     {"measured_points", t.measured_points},
                     {"ghost_points", t.ghost_points},
                     {"wall_samples", t.wall_samples},
                     {"covered_samples", t.covered_samples},
                     {"aligned", t.aligned},
                     {"correction_m", t.correction_m}});
  }
  j["worst_tiles"] = std::move(worst);
  return j;
}

MapFigures MapFromJson(const nlohmann::json& j) { return MapAt(j, "map"); }

nlohmann::json ToJson(const IcpPeerFigures& f) {
  return {{"frames", f.frames},
          {"ape", StatisticsJson(f.ape, false)},
          {"degenerate_frames", f.degenerate_frames},
          {"iterations_mean", f.iterations_mean},
          {"degenerate_threshold", f.degenerate_threshold},
          {"translation_eigen_min_median", f.translation_eigen_min_median},
          {"straight_frames", f.straight_frames},
          {"straight_translation_eigen_min_median", f.straight_translation_eigen_min_median},
          {"straight_information_along_axis_median", f.straight_information_along_axis_median},
          {"wall_time_s", f.wall_time_s}};
}

nlohmann::json ToJson(const RunTimingFigures& t) {
  nlohmann::json j = {{"wall_time_s", t.wall_time_s},
                      {"mapping_s", t.mapping_s},
                      {"mapping_share", t.mapping_share}};
  if (t.process_peak_rss_mb) j["process_peak_rss_mb"] = *t.process_peak_rss_mb;
  if (t.icp_peer_s) j["icp_peer_s"] = *t.icp_peer_s;
  return j;
}

nlohmann::json ToJson(const Verdict& v) {
  nlohmann::json checks = nlohmann::json::array();
  for (const QualityCheck& c : v.checks) {
    checks.push_back({{"check", c.check},
                      {"value", c.value},
                      {"limit", c.limit},
                      {"unit", c.unit},
                      {"at_most", c.at_most},
                      {"pass", c.pass}});
  }
  return {{"pass", v.pass}, {"failed", v.failed}, {"checks", checks}};
}

ReportFigures ReadReportFigures(const nlohmann::json& report) {
  ReportFigures r;
  if (const nlohmann::json* methods = Section(report, "methods")) {
    for (const auto& [name, m] : methods->items()) {
      if (const nlohmann::json* ape = Section(m, "ape")) {
        r.ape[name] = StatisticsAt(*ape, "methods." + name + ".ape", true);
      }
    }
  }
  if (const nlohmann::json* ablation = Section(report, "ablation")) {
    for (const auto& [variant, robots] : ablation->items()) {
      for (const auto& [robot, m] : robots.items()) {
        if (const nlohmann::json* ape = Section(m, "ape")) {
          r.ablation[variant][robot] =
              StatisticsAt(*ape, "ablation." + variant + "." + robot + ".ape", true);
        }
      }
    }
  }
  if (const nlohmann::json* missions = Section(report, "missions")) {
    for (const auto& [name, m] : missions->items())
      r.missions[name] = MissionAt(m, "missions." + name);
    if (const nlohmann::json* coop = Section(*missions, "cooperative")) {
      if (const nlohmann::json* nees = Section(*coop, "online_nees")) {
        for (const auto& [robot, n] : nees->items()) {
          r.online_nees[robot] = NeesAt(n, "missions.cooperative.online_nees." + robot);
        }
      }
    }
  }
  if (const nlohmann::json* map = Section(report, "map")) {
    for (const char* name : {"cooperative", "baseline"}) {
      if (const nlohmann::json* m = Section(*map, name))
        r.maps[name] = MapAt(*m, std::string("map.") + name);
    }
    const nlohmann::json* icp = Section(*map, "icp_lidar_only");
    if (icp != nullptr && !icp->is_null()) r.icp_peer = IcpPeerAt(*icp, "map.icp_lidar_only");
  }
  if (const nlohmann::json* timing = Section(report, "timing")) {
    if (const nlohmann::json* run = Section(*timing, "run"))
      r.run_timing = RunTimingAt(*run, "timing.run");
  }
  if (const nlohmann::json* verdict = Section(report, "verdict"))
    r.verdict = VerdictAt(*verdict, "verdict");
  return r;
}

}  // namespace pipeslam
