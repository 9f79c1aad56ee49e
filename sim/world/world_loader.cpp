#include "world/world_loader.h"

#include <filesystem>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "sensors/noise_presets.h"
#include "world/network_validation.h"

namespace pipeslam {
namespace {

// Bounds that keep a world file to something a mission can run on (without them a pipe of
// thousands of kilometres grows the world's memory until the process fails): coordinates,
// bores, bends and the network's length.
constexpr double kMaxCoordinate = 1e6;        // m
constexpr double kMinBore = 0.2, kMaxBore = 10.0;  // m; the robots are 0.15 m wide
constexpr double kMaxBendRadius = 1000.0;     // m
constexpr double kMaxNetworkLength = 100e3;   // m
constexpr double kMaxRoomSide = 1000.0;       // m

bool ValidUtf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    const int extra = c < 0x80 ? 0 : (c >> 5) == 0x6 ? 1 : (c >> 4) == 0xe ? 2 : (c >> 3) == 0x1e ? 3 : -1;
    if (extra < 0 || i + static_cast<std::size_t>(extra) >= s.size() + (extra == 0 ? 1 : 0)) return false;
    if (c == 0xc0 || c == 0xc1 || c > 0xf4) return false;  // overlong or beyond U+10FFFF
    for (int k = 1; k <= extra; ++k) {
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return false;
    }
    i += static_cast<std::size_t>(extra) + 1;
  }
  return true;
}

class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const YAML::Node& at, const std::string& what) const {
    const int line = at.Mark().line >= 0 ? at.Mark().line + 1 : 0;
    throw std::runtime_error(source_ + ":" + std::to_string(line) + ": " + what);
  }
  int Line(const YAML::Node& n) const { return n.Mark().line + 1; }

  void ExpectMap(const YAML::Node& n, const std::string& what) const {
    if (!n.IsMap()) Fail(n, what + " must be a mapping (key: value)");
  }

  void CheckKeys(const YAML::Node& n, const std::set<std::string>& allowed,
                 const std::string& where) const {
    for (const auto& kv : n) {
      const auto key = kv.first.as<std::string>();
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        Fail(kv.first, "unknown key '" + key + "' in " + where + " (allowed: " + list + ")");
      }
    }
  }

  double Number(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) Fail(n, what + " must be a number");
    try {
      const double v = n.as<double>();
      if (!std::isfinite(v)) Fail(n, what + " must be finite");
      return v;
    } catch (const YAML::Exception&) {
      Fail(n, what + " must be a number, got '" + n.Scalar() + "'");
    }
  }

  double Positive(const YAML::Node& n, const std::string& what) const {
    const double v = Number(n, what);
    if (v <= 0.0) Fail(n, what + " must be > 0, got " + n.Scalar());
    return v;
  }

  double Probability(const YAML::Node& n, const std::string& what) const {
    const double v = Number(n, what);
    if (v < 0.0 || v > 1.0) Fail(n, what + " must be within [0, 1], got " + n.Scalar());
    return v;
  }

  std::string String(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) Fail(n, what + " must be a string");
    if (!ValidUtf8(n.Scalar())) Fail(n, what + " is not valid UTF-8");
    if (n.Scalar().size() > 100000) Fail(n, what + " is longer than 100 000 bytes");
    return n.Scalar();
  }

  bool Bool(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) Fail(n, what + " must be true or false");
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      Fail(n, what + " must be true or false, got '" + n.Scalar() + "'");
    }
  }

  Eigen::Vector3d Vec(const YAML::Node& n, const std::string& what, bool allow_2d) const {
    if (!n.IsSequence() || !(n.size() == 3 || (allow_2d && n.size() == 2))) {
      Fail(n, what + (allow_2d ? " must be [x, y] or [x, y, z]" : " must be [x, y, z]"));
    }
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n.size(); ++i) {
      v[i] = Number(n[i], what);
      if (std::abs(v[i]) > kMaxCoordinate) Fail(n[i], what + " must be within 1000 km of the origin");
    }
    return v;
  }

  const YAML::Node Required(const YAML::Node& map, const std::string& key,
                            const std::string& where) const {
    const YAML::Node n = map[key];
    if (!n) Fail(map, where + " needs '" + key + "'");
    return n;
  }

  // Overrides of a settings struct: every key maps to one field.
  struct Field {
    double* value = nullptr;
    bool* flag = nullptr;
    int* integer = nullptr;
    enum class Check { kAny, kPositive, kProbability, kNonNegative } check = Check::kAny;
    double max = std::numeric_limits<double>::infinity();  // plausible bound (settings at load)
  };
  // Keys in `skip` are allowed and left to the caller.
  void Overrides(const YAML::Node& n, const std::map<std::string, Field>& fields,
                 const std::string& where, const std::set<std::string>& skip = {}) const {
    ExpectMap(n, where);
    std::set<std::string> allowed = skip;
    for (const auto& f : fields) allowed.insert(f.first);
    CheckKeys(n, allowed, where);
    for (const auto& kv : n) {
      const auto key = kv.first.as<std::string>();
      if (skip.count(key)) continue;
      const Field& f = fields.at(key);
      const std::string what = where + "." + key;
      if (f.flag) {
        *f.flag = Bool(kv.second, what);
      } else if (f.integer) {
        const double v = Positive(kv.second, what);
        if (v != std::floor(v)) Fail(kv.second, what + " must be a whole number");
        *f.integer = static_cast<int>(v);
      } else if (f.check == Field::Check::kPositive) {
        *f.value = Positive(kv.second, what);
      } else if (f.check == Field::Check::kProbability) {
        *f.value = Probability(kv.second, what);
      } else if (f.check == Field::Check::kNonNegative) {
        *f.value = Number(kv.second, what);
        if (*f.value < 0.0) Fail(kv.second, what + " must be >= 0");
      } else {
        *f.value = Number(kv.second, what);
      }
      if (f.value && std::abs(*f.value) > f.max) {
        std::ostringstream bound;
        bound << f.max;
        Fail(kv.second, what + " must be at most " + bound.str() + " (no sensor or robot is that far off)");
      }
    }
  }

 private:
  std::string source_;
};

using Check = Parser::Field::Check;
Parser::Field Pos(double* v, double max) { return {v, nullptr, nullptr, Check::kPositive, max}; }
Parser::Field NonNeg(double* v, double max) { return {v, nullptr, nullptr, Check::kNonNegative, max}; }
Parser::Field Prob(double* v) { return {v, nullptr, nullptr, Check::kProbability}; }
Parser::Field Any(double* v, double max) { return {v, nullptr, nullptr, Check::kAny, max}; }
Parser::Field Flag(bool* b) { return {nullptr, b, nullptr, Check::kAny}; }
Parser::Field Int(int* i) { return {nullptr, nullptr, i, Check::kPositive}; }

void ParseSensors(const Parser& p, const YAML::Node& n, SensorSettings& s) {
  p.ExpectMap(n, "sensors");
  p.CheckKeys(n, {"imu", "encoder", "ultrasonic", "gps", "broadcast", "lidar", "survey"}, "sensors");
  if (n["imu"]) {
    auto& i = s.imu;
    p.Overrides(n["imu"],
                {{"rate_hz", Pos(&i.rate_hz, 10000)},
                 {"gyro_noise_density", NonNeg(&i.gyro_noise_density, 1)},
                 {"gyro_random_walk", NonNeg(&i.gyro_random_walk, 1)},
                 {"gyro_bias_instability", NonNeg(&i.gyro_bias_instability, 1)},
                 {"accel_bias_instability", NonNeg(&i.accel_bias_instability, 10)},
                 {"gyro_bias_correlation_time_s", Pos(&i.gyro_bias_correlation_time_s, 1e+07)},
                 {"accel_bias_correlation_time_s", Pos(&i.accel_bias_correlation_time_s, 1e+07)},
                 {"orientation_sigma_rad", NonNeg(&i.orientation_sigma_rad, 3.2)},
                 {"accel_noise_density", NonNeg(&i.accel_noise_density, 10)},
                 {"accel_random_walk", NonNeg(&i.accel_random_walk, 10)},
                 {"gyro_turn_on_bias_sigma", NonNeg(&i.gyro_turn_on_bias_sigma, 1)},
                 {"accel_turn_on_bias_sigma", NonNeg(&i.accel_turn_on_bias_sigma, 10)},
                 {"gyro_lsb_rad_s", NonNeg(&i.gyro_lsb_rad_s, 0.1)},
                 {"accel_lsb_m_s2", NonNeg(&i.accel_lsb_m_s2, 1)}},
                "sensors.imu");
  }
  if (n["encoder"]) {
    auto& e = s.encoder;
    p.Overrides(n["encoder"], {{"rate_hz", Pos(&e.rate_hz, 10000)},
                               {"travel_noise_ratio", NonNeg(&e.travel_noise_ratio, 1)},
                               {"wheel_radius_tolerance", NonNeg(&e.wheel_radius_tolerance, 0.5)}},
                "sensors.encoder");
  }
  if (n["ultrasonic"]) {
    auto& u = s.ultrasonic;
    p.Overrides(n["ultrasonic"], {{"rate_hz", Pos(&u.rate_hz, 1000)},
                                  {"min_range_m", NonNeg(&u.min_range_m, 100)},
                                  {"max_range_m", Pos(&u.max_range_m, 100)},
                                  {"sigma_m", NonNeg(&u.sigma_m, 1)},
                                  {"cone_half_angle_deg", Pos(&u.cone_half_angle_deg, 90)},
                                  {"outlier_probability", Prob(&u.outlier_probability)},
                                  {"dropout_probability", Prob(&u.dropout_probability)},
                                  {"pan_rate_rad_s", Pos(&u.pan_rate_rad_s, 100)}},
                "sensors.ultrasonic");
  }
  if (n["gps"]) {
    auto& g = s.gps;
    p.Overrides(n["gps"], {{"rate_hz", Pos(&g.rate_hz, 100)},
                           {"sigma_horizontal_m", NonNeg(&g.sigma_horizontal_m, 100)},
                           {"sigma_vertical_m", NonNeg(&g.sigma_vertical_m, 100)},
                           {"reception_radius_m", NonNeg(&g.reception_radius_m, 1000)}},
                "sensors.gps");
  }
  if (n["broadcast"]) {
    auto& b = s.broadcast;
    p.Overrides(n["broadcast"], {{"pose_rate_hz", Pos(&b.pose_rate_hz, 1000)},
                                 {"latency_min_s", NonNeg(&b.latency_min_s, 60)},
                                 {"latency_mean_extra_s", NonNeg(&b.latency_mean_extra_s, 60)},
                                 {"loss_probability", Prob(&b.loss_probability)}},
                "sensors.broadcast");
  }
  if (n["lidar"]) {
    auto& l = s.lidar;
    p.Overrides(n["lidar"], {{"enabled", Flag(&l.enabled)},
                             {"channels", Int(&l.channels)},
                             {"fov_low_deg", Any(&l.fov_low_deg, 90)},
                             {"fov_high_deg", Any(&l.fov_high_deg, 90)},
                             {"columns", Int(&l.columns)},
                             {"sweep_period_s", Pos(&l.sweep_period_s, 10)},
                             {"sigma_m", NonNeg(&l.sigma_m, 1)},
                             {"min_range_m", NonNeg(&l.min_range_m, 1000)},
                             {"max_range_m", Pos(&l.max_range_m, 1000)},
                             {"frame_spacing_m", Pos(&l.frame_spacing_m, 1000)}},
                "sensors.lidar");
    if (l.fov_high_deg <= l.fov_low_deg) {
      p.Fail(n["lidar"], "sensors.lidar: fov_high_deg must be above fov_low_deg");
    }
  }
  if (n["survey"]) {
    auto& v = s.survey;
    p.Overrides(n["survey"], {{"position_sigma_m", Pos(&v.position_sigma_m, 100)},
                              {"rotation_sigma_rad", Pos(&v.rotation_sigma_rad, 3.2)}},
                "sensors.survey");
  }
  if (s.ultrasonic.max_range_m <= s.ultrasonic.min_range_m) {
    p.Fail(n, "sensors.ultrasonic: max_range_m must exceed min_range_m");
  }
}

void ParseSlip(const Parser& p, const YAML::Node& n, SlipSettings& s) {
  p.Overrides(n, {{"bend_slip_mean", NonNeg(&s.bend_slip_mean, 1)},
                  {"bend_slip_sigma", NonNeg(&s.bend_slip_sigma, 1)},
                  {"straight_events_per_km", NonNeg(&s.straight_events_per_km, 1000)},
                  {"straight_event_duration_s", NonNeg(&s.straight_event_duration_s, 3600)},
                  {"straight_event_max_ratio", NonNeg(&s.straight_event_max_ratio, 1)}},
              "slip");
  if (s.bend_slip_mean >= 0.5 || s.straight_event_max_ratio >= 0.9) {
    p.Fail(n, "slip: ratios must stay below 0.5 (bends) and 0.9 (events)");
  }
}

void ParseMission(const Parser& p, const YAML::Node& n, MissionSettings& m) {
  p.ExpectMap(n, "mission");
  if (n["route"]) m.route = p.String(n["route"], "mission.route");
  // (The node itself, not a copy: a copy has no line numbers for the messages.)
  p.Overrides(n, {{"d_min_m", Pos(&m.d_min_m, 100)},
                     {"d_max_cap_m", Pos(&m.d_max_cap_m, 100)},
                     {"los_clearance_m", NonNeg(&m.los_clearance_m, 10)},
                     {"mover_speed_m_s", Pos(&m.mover_speed_m_s, 5)},
                     {"max_accel_m_s2", Pos(&m.max_accel_m_s2, 100)},
                     {"max_yaw_accel_rad_s2", Pos(&m.max_yaw_accel_rad_s2, 100)},
                     {"k_p", Pos(&m.k_p, 1000)},
                     {"k_omega", Pos(&m.k_omega, 1000)},
                     {"k_roll", NonNeg(&m.k_roll, 1000)},
                     {"startup_still_s", Pos(&m.startup_still_s, 3600)},
                     {"control_rate_hz", Pos(&m.control_rate_hz, 10000)},
                     {"time_limit_factor", Pos(&m.time_limit_factor, 100)}},
              "mission", {"route"});
  if (m.d_max_cap_m <= m.d_min_m + 0.2) {
    p.Fail(n, "mission: d_max_cap_m must exceed d_min_m by at least 0.2 m");
  }
}

NodeType ParseNodeType(const Parser& p, const YAML::Node& n) {
  const std::string t = p.String(n, "node type");
  if (t == "opening") return NodeType::kOpening;
  if (t == "bend") return NodeType::kBend;
  if (t == "tee") return NodeType::kTee;
  if (t == "four-way" || t == "cross") return NodeType::kFourWay;
  p.Fail(n, "unknown node type '" + t + "' (opening, bend, tee, four-way)");
}

void ParseNetwork(const Parser& p, const YAML::Node& root, World& w) {
  const auto bore = [&p](const YAML::Node& n) {
    const double d = p.Positive(n, "inner_diameter_m");
    if (d < kMinBore || d > kMaxBore) p.Fail(n, "inner_diameter_m must be within [0.2, 10] m (the robots need room, a sewer is no tunnel)");
    return d;
  };
  const auto bend = [&p](const YAML::Node& n) {
    const double r = p.Positive(n, "radius_m");
    if (r > kMaxBendRadius) p.Fail(n, "bend radius_m must be at most 1000 m");
    return r;
  };
  const double default_id = root["inner_diameter_m"] ? bore(root["inner_diameter_m"]) : 0.0;
  const double default_radius = root["bend_radius_m"] ? bend(root["bend_radius_m"]) : 0.0;
  const YAML::Node nodes = p.Required(root, "nodes", "a pipe world");
  if (!nodes.IsSequence() || nodes.size() < 2) p.Fail(nodes, "nodes must list at least two nodes");
  for (const auto& n : nodes) {
    p.ExpectMap(n, "a node");
    p.CheckKeys(n, {"id", "type", "at", "radius_m"}, "node");
    NetworkNode node;
    node.id = p.String(p.Required(n, "id", "node"), "node id");
    node.type = ParseNodeType(p, p.Required(n, "type", "node '" + node.id + "'"));
    node.world_p = p.Vec(p.Required(n, "at", "node '" + node.id + "'"), "node.at", false);
    node.source_line = p.Line(n);
    if (node.type == NodeType::kBend) {
      if (n["radius_m"]) {
        node.bend_radius_m = bend(n["radius_m"]);
      } else if (default_radius > 0.0) {
        node.bend_radius_m = default_radius;
      } else {
        p.Fail(n, "bend '" + node.id + "' needs radius_m (or a top-level bend_radius_m)");
      }
    } else if (n["radius_m"]) {
      p.Fail(n["radius_m"], "radius_m is only for bends");
    }
    if (w.network.node_index.count(node.id)) p.Fail(n, "duplicate node id '" + node.id + "'");
    w.network.node_index[node.id] = static_cast<int>(w.network.nodes.size());
    w.network.nodes.push_back(node);
  }
  const YAML::Node pipes = p.Required(root, "pipes", "a pipe world");
  if (!pipes.IsSequence() || pipes.size() == 0) p.Fail(pipes, "pipes must be a non-empty list");
  auto lookup = [&](const YAML::Node& n) {
    const std::string id = p.String(n, "pipe end");
    const auto it = w.network.node_index.find(id);
    if (it == w.network.node_index.end()) p.Fail(n, "pipe refers to unknown node '" + id + "'");
    return it->second;
  };
  for (const auto& n : pipes) {
    NetworkPipe pipe;
    pipe.source_line = p.Line(n);
    pipe.inner_diameter_m = default_id;
    if (n.IsSequence()) {
      if (n.size() != 2) p.Fail(n, "a pipe is [from, to] or {from:, to:, inner_diameter_m:}");
      pipe.from = lookup(n[0]);
      pipe.to = lookup(n[1]);
    } else {
      p.ExpectMap(n, "a pipe");
      p.CheckKeys(n, {"from", "to", "inner_diameter_m"}, "pipe");
      pipe.from = lookup(p.Required(n, "from", "pipe"));
      pipe.to = lookup(p.Required(n, "to", "pipe"));
      if (n["inner_diameter_m"]) {
        pipe.inner_diameter_m = bore(n["inner_diameter_m"]);
      }
    }
    if (pipe.inner_diameter_m <= 0.0) {
      p.Fail(n, "pipe needs inner_diameter_m (or a top-level inner_diameter_m)");
    }
    if (pipe.from == pipe.to) p.Fail(n, "pipe joins node to itself");
    w.network.pipes.push_back(pipe);
  }
  w.network.IndexPipes();
  double length = 0.0;
  for (const NetworkPipe& pipe : w.network.pipes) {
    length += (w.network.nodes[pipe.to].world_p - w.network.nodes[pipe.from].world_p).norm();
  }
  if (length > kMaxNetworkLength) {
    p.Fail(pipes, "the network's pipes add up to " + std::to_string(static_cast<long long>(length / 1000.0)) +
                      " km: at most 100 km");
  }
  const YAML::Node routes = p.Required(root, "routes", "a pipe world");
  if (!routes.IsSequence() || routes.size() == 0) p.Fail(routes, "routes must be a non-empty list");
  for (const auto& n : routes) {
    p.ExpectMap(n, "a route");
    p.CheckKeys(n, {"name", "via"}, "route");
    Route r;
    r.source_line = p.Line(n);
    r.name = p.String(p.Required(n, "name", "route"), "route name");
    const YAML::Node via = p.Required(n, "via", "route '" + r.name + "'");
    if (!via.IsSequence() || via.size() < 2) p.Fail(via, "route via must list two or more nodes");
    for (const auto& v : via) r.via_nodes.push_back(lookup(v));
    w.routes.push_back(r);
  }
  // Topology and geometry checks that need the whole graph.
  for (const auto& problem : ValidateNetwork(w.network, w.routes)) {
    throw std::runtime_error(w.source_path + ":" + std::to_string(problem.line) + ": " +
                             problem.message);
  }
}

void ParseRoom(const Parser& p, const YAML::Node& root, World& w) {
  const YAML::Node room = p.Required(root, "room", "a room world");
  p.ExpectMap(room, "room");
  p.CheckKeys(room, {"size_m"}, "room");
  w.room.size_m = p.Vec(p.Required(room, "size_m", "room"), "room.size_m", false);
  for (int i = 0; i < 3; ++i) {
    if (w.room.size_m[i] <= 0.5 || w.room.size_m[i] > kMaxRoomSide) {
      p.Fail(room["size_m"], "room.size_m must be more than 0.5 m and at most 1000 m each way");
    }
  }
  if (const YAML::Node objects = root["objects"]) {
    if (!objects.IsSequence()) p.Fail(objects, "objects must be a list");
    for (const auto& n : objects) {
      p.ExpectMap(n, "an object");
      p.CheckKeys(n, {"shape", "center", "size", "radius_m", "height_m", "yaw_deg"}, "object");
      RoomObject o;
      const std::string shape = p.String(p.Required(n, "shape", "object"), "shape");
      o.center_m = p.Vec(p.Required(n, "center", "object"), "object.center", false);
      if (shape == "box") {
        o.shape = RoomObject::Shape::kBox;
        o.size_m = p.Vec(p.Required(n, "size", "box"), "box.size", false);
        if (o.size_m.minCoeff() <= 0.0) p.Fail(n["size"], "box.size must be > 0");
        if (n["yaw_deg"]) o.yaw_rad = p.Number(n["yaw_deg"], "yaw_deg") * M_PI / 180.0;
      } else if (shape == "cylinder") {
        o.shape = RoomObject::Shape::kCylinder;
        o.radius_m = p.Positive(p.Required(n, "radius_m", "cylinder"), "radius_m");
        o.height_m = p.Positive(p.Required(n, "height_m", "cylinder"), "height_m");
      } else if (shape == "sphere") {
        o.shape = RoomObject::Shape::kSphere;
        o.radius_m = p.Positive(p.Required(n, "radius_m", "sphere"), "radius_m");
      } else {
        p.Fail(n["shape"], "unknown shape '" + shape + "' (box, cylinder, sphere)");
      }
      w.room.objects.push_back(o);
    }
  }
  const YAML::Node routes = p.Required(root, "routes", "a room world");
  if (!routes.IsSequence() || routes.size() == 0) p.Fail(routes, "routes must be a non-empty list");
  for (const auto& n : routes) {
    p.ExpectMap(n, "a route");
    p.CheckKeys(n, {"name", "waypoints", "corner_radius_m"}, "route");
    Route r;
    r.source_line = p.Line(n);
    r.name = p.String(p.Required(n, "name", "route"), "route name");
    const YAML::Node wps = p.Required(n, "waypoints", "route '" + r.name + "'");
    if (!wps.IsSequence() || wps.size() < 2) p.Fail(wps, "waypoints must list two or more points");
    for (const auto& v : wps) {
      Eigen::Vector3d q = p.Vec(v, "waypoint", true);
      q.z() = 0.0;
      if (q.x() < 0.3 || q.y() < 0.3 || q.x() > w.room.size_m.x() - 0.3 ||
          q.y() > w.room.size_m.y() - 0.3) {
        p.Fail(v, "waypoint lies within 0.3 m of a wall or outside the room");
      }
      if (!r.waypoints.empty() && (q - r.waypoints.back()).norm() < 0.1) {
        p.Fail(v, "waypoint repeats the previous one");
      }
      r.waypoints.push_back(q);
    }
    if (n["corner_radius_m"]) r.corner_radius_m = p.Positive(n["corner_radius_m"], "corner_radius_m");
    w.routes.push_back(r);
  }
}

World Parse(const YAML::Node& root, const std::string& source) {
  Parser p(source);
  if (!root || root.IsNull()) throw std::runtime_error(source + ":1: the file is empty");
  p.ExpectMap(root, "a world file");
  p.CheckKeys(root, {"format", "name", "description", "kind", "inner_diameter_m", "bend_radius_m",
                     "nodes", "pipes", "routes", "room", "objects", "mission", "noise", "sensors", "slip", "mesh",
                     "floor_below_axis_m"},
              "the world file");
  const YAML::Node format = p.Required(root, "format", "a world file");
  if (p.String(format, "format") != "pipeslam-world/1") {
    p.Fail(format, "unsupported format '" + format.Scalar() + "' (expected pipeslam-world/1)");
  }
  World w;
  w.source_path = source;
  w.name = p.String(p.Required(root, "name", "a world file"), "name");
  if (root["description"]) w.description = p.String(root["description"], "description");
  const std::string kind = p.String(p.Required(root, "kind", "a world file"), "kind");
  if (kind == "pipes") {
    w.kind = World::Kind::kPipes;
    ParseNetwork(p, root, w);
    if (root["floor_below_axis_m"]) w.floor_below_axis_m = p.Positive(root["floor_below_axis_m"], "floor_below_axis_m");
  } else if (kind == "room") {
    w.kind = World::Kind::kRoom;
    ParseRoom(p, root, w);
  } else {
    p.Fail(root["kind"], "kind must be 'pipes' or 'room', got '" + kind + "'");
  }
  if (root["mission"]) ParseMission(p, root["mission"], w.mission);
  if (root["noise"]) w.noise_preset = p.String(root["noise"], "noise");
  const std::optional<NoisePreset> preset = ParseNoisePreset(w.noise_preset);
  if (!preset) {
    std::string names;
    for (const std::string& n : NoisePresetNames()) names += (names.empty() ? "" : ", ") + n;
    p.Fail(root["noise"], "noise: unknown preset '" + w.noise_preset + "' (" + names + ")");
  }
  ApplyNoisePreset(*preset, w.sensors, w.slip);
  if (root["sensors"]) ParseSensors(p, root["sensors"], w.sensors);
  if (root["slip"]) ParseSlip(p, root["slip"], w.slip);
  if (const YAML::Node m = root["mesh"]) {
    p.ExpectMap(m, "mesh");
    p.CheckKeys(m, {"file", "metres_per_unit", "up"}, "mesh");
    ImportedMesh mesh;
    std::filesystem::path file = p.String(p.Required(m, "file", "mesh"), "mesh.file");
    if (file.is_relative()) file = std::filesystem::path(source).parent_path() / file;
    mesh.file = file.string();
    if (m["metres_per_unit"]) mesh.metres_per_unit = p.Positive(m["metres_per_unit"], "mesh.metres_per_unit");
    if (m["up"]) {
      const std::string up = p.String(m["up"], "mesh.up");
      if (up != "z" && up != "y") p.Fail(m["up"], "mesh.up must be z or y");
      mesh.y_up = up == "y";
    }
    w.mesh = mesh;
  }
  w.MissionRoute();  // the named route must exist
  return w;
}

}  // namespace

World LoadWorldText(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw std::runtime_error(source_name + ":" + std::to_string(e.mark.line + 1) +
                             ": YAML syntax error: " + e.msg);
  }
  return Parse(root, source_name);
}

World LoadWorldFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open world file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return LoadWorldText(buffer.str(), path.string());
}

std::filesystem::path BuiltinWorldsDir() {
  if (const char* env = std::getenv("PIPESLAM_ASSETS")) {
    return std::filesystem::path(env) / "worlds";
  }
  return std::filesystem::path(PIPESLAM_SOURCE_ASSETS) / "worlds";
}

std::vector<std::string> BuiltinWorldNames() { return {"room", "simple-pipe", "kunming"}; }

World LoadWorld(const std::string& name_or_path) {
  for (const auto& name : BuiltinWorldNames()) {
    if (name == name_or_path) return LoadWorldFile(BuiltinWorldsDir() / (name + ".yaml"));
  }
  if (std::filesystem::exists(name_or_path)) return LoadWorldFile(name_or_path);
  std::string names;
  for (const auto& n : BuiltinWorldNames()) names += (names.empty() ? "" : ", ") + n;
  throw std::runtime_error(name_or_path + ": no such world (built-in: " + names +
                           "; or give a path to a .yaml file)");
}

}  // namespace pipeslam
