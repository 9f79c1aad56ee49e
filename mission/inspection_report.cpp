#include "inspection_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <ctime>
#include <stdexcept>
#include <vector>

#include <sys/stat.h>

#include "geometry/route_path.h"
#include "version.h"
#include "world/world_loader.h"

namespace pipeslam {
namespace {

std::string Escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", digits, v);
  return text;
}

nlohmann::json ReadJson(const std::filesystem::path& file) {
  std::ifstream in(file);
  // The run folder's own file name only: the message reaches a browser.
  const std::string name = file.filename().string();
  if (!in) throw std::runtime_error(name + ": missing (the run has not finished, or its folder is not a run)");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(name + ": not JSON (" + e.what() + ")");
  }
}

double Number(const nlohmann::json& j, const char* key, double fallback = NAN) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

std::string Text(const nlohmann::json& j, const char* key, const std::string& fallback = "") {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : fallback;
}

struct Observation {
  long id = 0;
  double chainage_m = 0.0;
  std::string note, created_at;
  Eigen::Vector3d world_p = Eigen::Vector3d::Zero();  // the route's axis at the chainage
};

struct ReportData {
  World world;
  RoutePath path;
  nlohmann::json report, manifest;
  std::vector<Observation> observations;  // by chainage
};

ReportData Load(const InspectionReportInput& input) {
  ReportData d;
  const auto world_file = input.run_dir / "world.yaml";
  if (!std::filesystem::exists(world_file)) {
    throw std::runtime_error("world.yaml: missing (not a run folder written by pipeslam)");
  }
  d.world = LoadWorldFile(world_file);
  d.path = RoutePath::FromWorld(d.world);
  d.report = ReadJson(input.run_dir / "report.json");
  d.manifest = std::filesystem::exists(input.run_dir / "manifest.json") ? ReadJson(input.run_dir / "manifest.json")
                                                                           : nlohmann::json::object();
  if (input.observations.is_array()) {
    for (const auto& a : input.observations) {
      Observation o;
      o.id = a.value("id", 0L);
      o.chainage_m = Number(a, "chainage_m", 0.0);
      o.note = Text(a, "note");
      o.created_at = Text(a, "created_at");
      o.world_p = d.path.At(std::clamp(o.chainage_m, 0.0, d.path.Length())).center;
      d.observations.push_back(o);
    }
  }
  std::stable_sort(d.observations.begin(), d.observations.end(),
                   [](const Observation& a, const Observation& b) { return a.chainage_m < b.chainage_m; });
  return d;
}

// 1, 2 or 5 times a power of ten, near `rough`.
double NiceStep(double rough) {
  const double decade = std::pow(10.0, std::floor(std::log10(std::max(rough, 1e-6))));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * decade >= rough) return m * decade;
  }
  return 10.0 * decade;
}

// A chainage label with the decimals its tick step needs (0.5 m steps: one).
std::string Metres(double m, double step) {
  if (m >= 1000.0 && std::fmod(m, 1000.0) == 0.0) return Fixed(m / 1000.0, 0) + " km";
  return Fixed(m, step >= 1.0 ? 0 : 1) + " m";
}

// The network from above (north up): every pipe in grey, the route in blue with a tick and its
// chainage every `step` metres, the openings, the observations numbered in chainage order, a
// scale bar.
std::string RouteSvg(const ReportData& d, double* step_out) {
  std::vector<Eigen::Vector2d> pts;
  for (const auto& n : d.world.network.nodes) pts.push_back(n.world_p.head<2>());
  for (const auto& s : d.path.Samples()) pts.push_back(s.center.head<2>());
  if (d.world.kind == World::Kind::kRoom) {
    pts.push_back({0.0, 0.0});
    pts.push_back(d.world.room.size_m.head<2>());
  }
  Eigen::Vector2d lo = pts.front(), hi = pts.front();
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(Eigen::Vector2d(1.0, 1.0));
  constexpr double kWidth = 1000.0, kMaxHeight = 640.0, kPad = 48.0;
  const double k = std::min((kWidth - 2 * kPad) / extent.x(), (kMaxHeight - 2 * kPad) / extent.y());
  const double height = extent.y() * k + 2 * kPad;
  const auto X = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(kPad + (p.x() - lo.x()) * k, kPad + (hi.y() - p.y()) * k);
  };
  std::string svg = "<svg class=\"route\" viewBox=\"0 0 " + Fixed(kWidth, 0) + " " + Fixed(height, 0) +
                    "\" xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" aria-label=\"the route from above\">\n";
  if (d.world.kind == World::Kind::kRoom) {
    const Eigen::Vector2d a = X({0.0, d.world.room.size_m.y()});
    svg += "<rect x=\"" + Fixed(a.x(), 1) + "\" y=\"" + Fixed(a.y(), 1) + "\" width=\"" +
           Fixed(d.world.room.size_m.x() * k, 1) + "\" height=\"" + Fixed(d.world.room.size_m.y() * k, 1) +
           "\" class=\"room\"/>\n";
  }
  for (const auto& p : d.world.network.pipes) {
    const Eigen::Vector2d a = X(d.world.network.nodes[p.from].world_p.head<2>());
    const Eigen::Vector2d b = X(d.world.network.nodes[p.to].world_p.head<2>());
    svg += "<line x1=\"" + Fixed(a.x(), 1) + "\" y1=\"" + Fixed(a.y(), 1) + "\" x2=\"" + Fixed(b.x(), 1) +
           "\" y2=\"" + Fixed(b.y(), 1) + "\" class=\"pipe\"/>\n";
  }
  // The route, thinned to points a pixel apart.
  svg += "<polyline class=\"path\" points=\"";
  Eigen::Vector2d last(-1e9, -1e9);
  for (const auto& s : d.path.Samples()) {
    const Eigen::Vector2d q = X(s.center.head<2>());
    if ((q - last).norm() < 1.0 && &s != &d.path.Samples().back()) continue;
    svg += Fixed(q.x(), 1) + "," + Fixed(q.y(), 1) + " ";
    last = q;
  }
  svg += "\"/>\n";
  // Ticks about every 60 px of route on paper.
  const double length = d.path.Length();
  const double step = NiceStep(60.0 / k);
  *step_out = step;
  std::vector<Eigen::Vector2d> labels;
  for (double s = 0.0; s <= length + 1e-9; s += step) {
    const PathPoint at = d.path.At(s);
    const Eigen::Vector2d q = X(at.center.head<2>());
    Eigen::Vector2d t(at.tangent.x(), -at.tangent.y());  // into the picture's frame (y down)
    if (t.norm() < 1e-6) t = Eigen::Vector2d(1.0, 0.0);
    t.normalize();
    const Eigen::Vector2d n(-t.y(), t.x());
    const Eigen::Vector2d a = q - 5.0 * n, b = q + 5.0 * n, l = q + 16.0 * n;
    svg += "<line x1=\"" + Fixed(a.x(), 1) + "\" y1=\"" + Fixed(a.y(), 1) + "\" x2=\"" + Fixed(b.x(), 1) +
           "\" y2=\"" + Fixed(b.y(), 1) + "\" class=\"tick\"/>\n";
    const bool clear = std::none_of(labels.begin(), labels.end(),
                                    [&](const Eigen::Vector2d& o) { return (o - l).norm() < 44.0; });
    if (clear) {
      labels.push_back(l);
      svg += "<text x=\"" + Fixed(l.x(), 1) + "\" y=\"" + Fixed(l.y() + 4.0, 1) + "\" class=\"chainage\">" +
             Metres(s, step) + "</text>\n";
    }
  }
  for (const auto& n : d.world.network.nodes) {
    if (n.type != NodeType::kOpening) continue;
    const Eigen::Vector2d q = X(n.world_p.head<2>());
    svg += "<circle cx=\"" + Fixed(q.x(), 1) + "\" cy=\"" + Fixed(q.y(), 1) + "\" r=\"5\" class=\"opening\"/>" +
           "<text x=\"" + Fixed(q.x() + 8.0, 1) + "\" y=\"" + Fixed(q.y() - 8.0, 1) + "\" class=\"node\">" +
           Escape(n.id) + "</text>\n";
  }
  for (std::size_t i = 0; i < d.observations.size(); ++i) {
    const Eigen::Vector2d q = X(d.observations[i].world_p.head<2>());
    svg += "<circle cx=\"" + Fixed(q.x(), 1) + "\" cy=\"" + Fixed(q.y(), 1) + "\" r=\"7\" class=\"observation\"/>" +
           "<text x=\"" + Fixed(q.x(), 1) + "\" y=\"" + Fixed(q.y() + 3.5, 1) + "\" class=\"observation-number\">" +
           std::to_string(i + 1) + "</text>\n";
  }
  const double bar = NiceStep(0.2 * extent.x());
  svg += "<line x1=\"" + Fixed(kPad, 1) + "\" y1=\"" + Fixed(height - 16.0, 1) + "\" x2=\"" +
         Fixed(kPad + bar * k, 1) + "\" y2=\"" + Fixed(height - 16.0, 1) + "\" class=\"scale\"/>" +
         "<text x=\"" + Fixed(kPad, 1) + "\" y=\"" + Fixed(height - 22.0, 1) + "\" class=\"node\">" + Metres(bar, bar) +
         "</text>\n";
  svg += "<text x=\"" + Fixed(kWidth - kPad, 1) + "\" y=\"24\" class=\"node\">N &#8593;</text>\n</svg>\n";
  return svg;
}

std::string Row(const std::vector<std::string>& cells, const char* tag = "td") {
  std::string out = "<tr>";
  for (const auto& c : cells) out += std::string("<") + tag + ">" + c + "</" + tag + ">";
  return out + "</tr>\n";
}

std::string HeaderSection(const InspectionReportInput& input, const ReportData& d) {
  const nlohmann::json& w = d.manifest.contains("world") ? d.manifest["world"] : nlohmann::json::object();
  const bool room = d.world.kind == World::Kind::kRoom;
  const double diameter = Number(w, "inner_diameter_m",
                                 d.world.network.pipes.empty() ? NAN : d.world.network.pipes.front().inner_diameter_m);
  std::string noise = d.world.noise_preset;
  if (d.report.contains("missions") && d.report["missions"].contains("cooperative")) {
    noise = Text(d.report["missions"]["cooperative"], "noise", noise);
  }
  // When the results were written (a run folder copied into the index has no other record of it).
  std::string date = Text(input.run, "finished_at", Text(input.run, "created_at", "not recorded"));
  struct stat st {};
  if (::stat((input.run_dir / "report.json").c_str(), &st) == 0) {
    std::tm utc{};
    char text[32];
    if (gmtime_r(&st.st_mtime, &utc) && std::strftime(text, sizeof(text), "%Y-%m-%d %H:%M", &utc)) date = text;
  }
  const bool lidar = d.manifest.contains("parameters") && d.manifest["parameters"].value("lidar", false);
  std::string out = "<header>\n<h1>Inspection report</h1>\n<table class=\"meta\">\n";
  out += Row({"Network", Escape(d.world.name) + (d.world.description.empty() ? "" : " <span class=\"muted\">(" + Escape(d.world.description) + ")</span>")});
  out += Row({"Route", Escape(d.world.MissionRoute().name) + ", " + Fixed(d.path.Length(), 1) + " m"});
  out += Row({"Pipe", room ? std::string("none (a room: flat floor)")
                           : "inner diameter " + Fixed(diameter * 1000.0, 0) + " mm, network " +
                                 Fixed(Number(w, "length_m", NAN), 0) + " m"});
  out += Row({"Run", Escape(Text(input.run, "id", input.run_dir.filename().string())) + ", " +
                         Escape(Text(input.run, "status", "finished"))});
  out += Row({"Results written (UTC)", Escape(date)});
  out += Row({"Seed", d.report.contains("seed") ? d.report["seed"].dump() : std::string("n/a")});
  out += Row({"Noise preset", Escape(noise)});
  out += Row({"Leader LiDAR", !lidar ? "off (no map)" : room ? "on (the map)" : "on (the map and the wall factor)"});
  out += "</table>\n</header>\n";
  return out;
}

std::string RouteSection(const ReportData& d) {
  double step = 0.0;
  const std::string svg = RouteSvg(d, &step);
  return "<section>\n<h2>Route</h2>\n" + svg + "<p class=\"muted\">Chainage along the route from its start" +
         (d.world.kind == World::Kind::kRoom ? "" : " (the first opening)") + ", a tick every " + Metres(step, step) +
         "; numbered circles are the observations below.</p>\n</section>\n";
}

std::string ResultsSection(const ReportData& d) {
  std::string out = "<section>\n<h2>Results</h2>\n";
  const nlohmann::json& verdict = d.report.contains("verdict") ? d.report["verdict"] : nlohmann::json::object();
  if (verdict.contains("pass")) {
    const bool pass = verdict["pass"].get<bool>();
    out += std::string("<p class=\"verdict ") + (pass ? "pass" : "fail") + "\">Quality verdict: " +
           (pass ? "PASS" : "FAIL") + " (" + std::to_string(verdict.value("failed", 0)) + " of " +
           std::to_string(verdict.contains("checks") ? verdict["checks"].size() : 0) + " checks failed)</p>\n";
  }
  // Trajectory error against the truth (APE on the translation, no alignment).
  const std::pair<const char*, const char*> methods[] = {
      {"cooperative_leader", "cooperative Leader"},       {"cooperative_follower", "cooperative Follower"},
      {"baseline", "baseline (IMU + odometry, one robot)"}, {"cooperative_leader_online", "cooperative Leader, online"},
      {"baseline_online", "baseline, online"}};
  out += "<h3>Trajectory error (APE, m)</h3>\n<table class=\"figures\">\n" +
         Row({"method", "rmse", "mean", "median", "max"}, "th");
  const nlohmann::json& m = d.report.contains("methods") ? d.report["methods"] : nlohmann::json::object();
  for (const auto& [key, label] : methods) {
    if (!m.contains(key) || !m[key].contains("ape")) continue;
    const auto& a = m[key]["ape"];
    out += Row({label, Fixed(Number(a, "rmse"), 4), Fixed(Number(a, "mean"), 4), Fixed(Number(a, "median"), 4),
                Fixed(Number(a, "max"), 4)});
  }
  const nlohmann::json& map = d.report.contains("map") ? d.report["map"] : nlohmann::json::object();
  if (map.contains("icp_lidar_only") && map["icp_lidar_only"].contains("ape")) {
    const auto& a = map["icp_lidar_only"]["ape"];
    out += Row({"LiDAR only (ICP, for comparison)", Fixed(Number(a, "rmse"), 4), Fixed(Number(a, "mean"), 4),
                Fixed(Number(a, "median"), 4), Fixed(Number(a, "max"), 4)});
  }
  out += "</table>\n";
  if (map.contains("cooperative")) {
    const auto& c = map["cooperative"];
    const auto& local = c.contains("local") ? c["local"] : nlohmann::json::object();
    out += "<h3>Map quality (the Leader's map against the true wall)</h3>\n<table class=\"figures\">\n" +
           Row({"", "global", "local (each 10 m tile aligned)"}, "th");
    out += Row({"surface rmse (m)", Fixed(Number(c, "surface_rmse_m"), 3), Fixed(Number(local, "surface_rmse_m"), 3)});
    out += Row({"ghosting (%)", Fixed(100.0 * Number(c, "ghosting"), 2), Fixed(100.0 * Number(local, "ghosting"), 2)});
    out += Row({"coverage (%)", Fixed(100.0 * Number(c, "coverage"), 2), Fixed(100.0 * Number(local, "coverage"), 2)});
    out += "</table>\n";
  }
  if (verdict.contains("checks") && verdict["checks"].is_array()) {
    out += "<h3>Checks</h3>\n<table class=\"figures\">\n" + Row({"check", "value", "limit", ""}, "th");
    for (const auto& c : verdict["checks"]) {
      const std::string unit = Text(c, "unit");
      const bool at_most = c.value("at_most", true);
      const bool pass = c.value("pass", false);
      out += Row({Escape(Text(c, "check")), Fixed(Number(c, "value"), unit == "%" ? 2 : 4) + " " + Escape(unit),
                  std::string(at_most ? "&le; " : "&ge; ") + Fixed(Number(c, "limit"), 2) + " " + Escape(unit),
                  std::string("<span class=\"") + (pass ? "pass\">pass" : "fail\">FAIL") + "</span>"});
    }
    out += "</table>\n";
  }
  return out + "</section>\n";
}

bool HasMap(const ReportData& d) {
  if (!d.manifest.contains("files") || !d.manifest["files"].is_array()) return false;
  return std::any_of(d.manifest["files"].begin(), d.manifest["files"].end(),
                     [](const nlohmann::json& f) { return Text(f, "kind") == "map/cloud"; });
}

std::string ObservationsSection(const ReportData& d) {
  std::string out = "<section class=\"observations\">\n<h2>Observations</h2>\n";
  if (d.observations.empty()) {
    return out + "<p class=\"muted\">None recorded for this run (add them in the review).</p>\n</section>\n";
  }
  out += "<table class=\"figures\">\n" + Row({"#", "chainage (m)", "x (m)", "y (m)", "z (m)", "note", "recorded (UTC)"}, "th");
  for (std::size_t i = 0; i < d.observations.size(); ++i) {
    const Observation& o = d.observations[i];
    out += Row({std::to_string(i + 1), Fixed(o.chainage_m, 2), Fixed(o.world_p.x(), 2), Fixed(o.world_p.y(), 2),
                Fixed(o.world_p.z(), 2), Escape(o.note), Escape(o.created_at)});
  }
  out += "</table>\n<p class=\"muted\">Positions are the route's axis at the chainage, in the world frame.</p>\n";
  if (!HasMap(d)) {
    return out + "<p class=\"muted\">No views: this run has no map (the Leader's LiDAR was off).</p>\n</section>\n";
  }
  for (std::size_t i = 0; i < d.observations.size(); ++i) {
    const Observation& o = d.observations[i];
    out += "<figure class=\"snapshot\"><img src=\"snapshot?view=interior&amp;chainage=" + Fixed(o.chainage_m, 2) +
           "&amp;size=640x360\" alt=\"the map at " + Fixed(o.chainage_m, 1) + " m\" width=\"640\" height=\"360\">" +
           "<figcaption>" + std::to_string(i + 1) + ". " + Fixed(o.chainage_m, 1) + " m: " + Escape(o.note) +
           "</figcaption></figure>\n";
  }
  return out + "</section>\n";
}

std::string PictureCaption(const std::string& file) {
  const std::string stem = std::filesystem::path(file).stem().string();
  if (stem == "overview") return "The network and the trajectories from above";
  if (stem == "map") return "The Leader's map";
  if (stem == "ape") return "Trajectory error over time and chainage";
  double m = 0.0;
  if (std::sscanf(stem.c_str(), "interior_%lfm", &m) == 1) return "Inside the pipe at " + Fixed(m, 0) + " m";
  if (std::sscanf(stem.c_str(), "unrolled_%lfm", &m) == 1) return "The wall unrolled from " + Fixed(m, 0) + " m";
  return stem;
}

std::string PicturesSection(const ReportData& d) {
  std::string out = "<section class=\"pictures\">\n<h2>Pictures</h2>\n";
  int n = 0;
  if (d.manifest.contains("files") && d.manifest["files"].is_array()) {
    for (const auto& f : d.manifest["files"]) {
      if (Text(f, "kind") != "image") continue;
      const std::string path = Text(f, "path");
      out += "<figure><img src=\"files/" + Escape(path) + "\" alt=\"" + Escape(path) + "\"><figcaption>" +
             Escape(PictureCaption(path)) + " <span class=\"muted\">(" + Escape(path) + ")</span></figcaption></figure>\n";
      ++n;
    }
  }
  if (n == 0) out += "<p class=\"muted\">None: the run was made without pictures (pipeslam render DIR makes them).</p>\n";
  return out + "</section>\n";
}

constexpr const char* kStyle = R"(
body { font: 11pt/1.35 system-ui, sans-serif; color: #1a1a1a; margin: 24px auto; max-width: 1000px; }
h1 { font-size: 20pt; margin: 0 0 8px; } h2 { font-size: 14pt; border-bottom: 1px solid #999; margin-top: 20px; }
h3 { font-size: 11pt; margin: 12px 0 4px; }
table { border-collapse: collapse; break-inside: avoid; } h2, h3 { break-after: avoid; }
th, table.meta td:first-child { white-space: nowrap; } td, th { padding: 2px 10px 2px 0; text-align: left; vertical-align: top; }
table.figures td, table.figures th { border-bottom: 1px solid #ddd; }
table.figures td:not(:first-child) { font-variant-numeric: tabular-nums; }
.muted { color: #666; font-size: 9pt; }
.verdict { font-weight: bold; padding: 4px 8px; display: inline-block; }
.verdict.pass, span.pass { color: #176b2c; } .verdict.fail, span.fail { color: #b00020; }
.verdict.pass { border: 2px solid #176b2c; } .verdict.fail { border: 2px solid #b00020; }
svg.route { width: 100%; height: auto; border: 1px solid #ccc; }
svg .pipe { stroke: #bbb; stroke-width: 5; stroke-linecap: round; }
svg .room { fill: #f4f4f4; stroke: #999; }
svg .path { fill: none; stroke: #1f5fbf; stroke-width: 2; }
svg .tick { stroke: #1f5fbf; stroke-width: 1.5; } svg .scale { stroke: #222; stroke-width: 3; }
svg .chainage { font-size: 11px; fill: #1f5fbf; text-anchor: middle; } svg .node { font-size: 12px; fill: #222; }
svg .opening { fill: #fff; stroke: #222; stroke-width: 2; }
svg .observation { fill: #c62828; } svg .observation-number { font-size: 9px; fill: #fff; text-anchor: middle; font-weight: bold; }
figure { margin: 10px 0; break-inside: avoid; } figure img { max-width: 100%; border: 1px solid #ccc; }
figcaption { font-size: 9pt; }
footer { margin-top: 24px; }
@page { size: A4; margin: 14mm; }
@media print { body { margin: 0; max-width: none; } section.pictures, section.observations { break-before: page; } }
)";

}  // namespace

std::string InspectionReportHtml(const InspectionReportInput& input) {
  const ReportData d = Load(input);
  std::string html = "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Inspection report: " +
                     Escape(d.world.name) + ", " + Escape(Text(input.run, "id", input.run_dir.filename().string())) +
                     "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n";
  html += HeaderSection(input, d);
  html += RouteSection(d);
  html += ResultsSection(d);
  html += ObservationsSection(d);
  html += PicturesSection(d);
  html += "<footer class=\"muted\">pipeslam " + std::string(kPipeslamVersion) +
          ". The figures are against the simulator's truth; print with the browser's Print (to PDF).</footer>\n";
  return html + "</body>\n</html>\n";
}

std::string ObservationsCsv(const InspectionReportInput& input) {
  const ReportData d = Load(input);
  // RFC 4180 quoting; a note that a spreadsheet would take for a formula starts with a quote.
  const auto field = [](std::string text) {
    if (!text.empty() && std::string("=+-@\t\r").find(text.front()) != std::string::npos) text = "'" + text;
    std::string out = "\"";
    for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
  };
  std::string csv = "observation,chainage_m,x_m,y_m,z_m,note,recorded_utc\r\n";
  for (std::size_t i = 0; i < d.observations.size(); ++i) {
    const Observation& o = d.observations[i];
    csv += std::to_string(i + 1) + "," + Fixed(o.chainage_m, 3) + "," + Fixed(o.world_p.x(), 3) + "," +
           Fixed(o.world_p.y(), 3) + "," + Fixed(o.world_p.z(), 3) + "," + field(o.note) + "," + field(o.created_at) +
           "\r\n";
  }
  return csv;
}

}  // namespace pipeslam
