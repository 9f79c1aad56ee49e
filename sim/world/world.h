// A world as the YAML file describes it: either a pipe network (a 3D graph of openings,
// junctions and bends joined by straight pipes) or a room with objects, plus the noise and
// robot settings of the mission. Derived geometry (mesh, route path) lives in geometry/.
#pragma once

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "sensors/sensor_settings.h"

namespace pipeslam {

enum class NodeType { kOpening, kBend, kTee, kFourWay };
const char* NodeTypeName(NodeType type);

struct NetworkNode {
  std::string id;
  NodeType type = NodeType::kOpening;
  Eigen::Vector3d world_p = Eigen::Vector3d::Zero();  // centreline point, metres
  double bend_radius_m = 0.0;                          // bends: centreline radius of the arc
  int source_line = 0;                                 // for messages that point at the file
};

struct NetworkPipe {
  int from = -1;  // node indices
  int to = -1;
  double inner_diameter_m = 0.0;
  int source_line = 0;
};

struct PipeNetwork {
  std::vector<NetworkNode> nodes;
  std::vector<NetworkPipe> pipes;
  std::map<std::string, int> node_index;
  // The pipes at each node (indices into pipes, in pipe order), filled by IndexPipes() once the
  // pipes are in. BranchesAt reads it, and scans every pipe when it is out of date (the counts
  // differ), so a network built by hand stays correct, only slower.
  std::vector<std::vector<int>> pipes_at;
  std::size_t indexed_pipes = 0;
  void IndexPipes();
};

struct RoomObject {
  enum class Shape { kBox, kCylinder, kSphere } shape = Shape::kBox;
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Ones();  // box: edge lengths
  double radius_m = 0.5;                              // cylinder, sphere
  double height_m = 1.0;                              // cylinder (vertical)
  double yaw_rad = 0.0;                               // box
};

struct Room {
  Eigen::Vector3d size_m{10.0, 8.0, 3.0};  // floor at z = 0 spanning [0, sx] x [0, sy]
  std::vector<RoomObject> objects;
};

struct Route {
  std::string name;
  std::vector<int> via_nodes;             // pipes: node indices from opening to opening
  std::vector<Eigen::Vector3d> waypoints; // room: floor waypoints
  double corner_radius_m = 0.5;           // room: fillet at waypoint corners
  int source_line = 0;
};

// Creep-cycle and controller settings (paper, section 2.2). Defaults are ours: the paper gives
// no figures for them.
struct MissionSettings {
  std::string route;                 // route name; empty: the first route
  double d_min_m = 0.6;              // contraction distance, centre to centre
  double d_max_cap_m = 3.0;          // extension limit on straights (ultrasonic and radio)
  double los_clearance_m = 0.04;     // the beam must clear walls by this much around the ray
  double mover_speed_m_s = 0.3;
  double max_accel_m_s2 = 0.5;
  double max_yaw_accel_rad_s2 = 3.0;
  double k_p = 0.8;                  // eq. (4) gain, 1/s
  double k_omega = 1.5;              // eq. (5) gain, 1/s
  double k_roll = 2.0;               // pipe-invert keeping: yaw rate per rad of roll
  double startup_still_s = 2.0;      // both robots stand still first (IMU bias)
  double control_rate_hz = 20.0;
  double time_limit_factor = 4.0;    // give up after this many times the nominal mission time
};

// A world whose wall is a CAD mesh (`pipeslam import`): the simulator ray casts against it; the
// network (from the same import) gives the route and the floor.
struct ImportedMesh {
  std::string file;               // absolute, or relative to the world file's folder
  double metres_per_unit = 1.0;
  bool y_up = false;
};

struct World {
  std::string name;
  std::string description;
  std::string source_path;
  enum class Kind { kPipes, kRoom } kind = Kind::kPipes;
  PipeNetwork network;
  Room room;
  std::vector<Route> routes;
  MissionSettings mission;
  std::string noise_preset = "datasheet";  // sensors/noise_presets.h; sensors and slip start from it
  SensorSettings sensors;
  SlipSettings slip;
  std::optional<ImportedMesh> mesh;
  // Pipes whose profile is not round (a walk-in sewer's vault): the floor lies this far below
  // the centreline instead of one inner radius. 0: round pipes.
  double floor_below_axis_m = 0.0;

  const Route& MissionRoute() const;
};

}  // namespace pipeslam
