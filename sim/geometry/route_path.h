// The drivable path of a route: the centreline from opening to opening (bends and junction
// turns filleted), sampled with its frame, and the floor strip the robots drive on. Chainage
// s is distance along the centreline, as pipeline operators measure it.
//
// Floor model: in a pipe the floor is the wall itself; a point at lateral arc length y from the
// invert (the lowest line) sits at angle y / r around the axis. In a room the floor is the
// plane z = 0 and y is a plain sideways offset. Inside a junction the floor is approximated by
// the filleted invert line (the true union-of-cylinders floor is within millimetres of it for
// the robots' lateral excursions). A world with a non-round profile gives the floor's depth
// below the centreline; the floor is then taken as a circle of that radius about the axis.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <atomic>
#include <utility>
#include <vector>

#include "core/types.h"

#include "world/world.h"

namespace pipeslam {

struct PathPoint {
  double s_m = 0.0;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // centreline (room: floor point)
  Eigen::Vector3d tangent = Eigen::Vector3d::UnitX();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();     // perpendicular to tangent, towards +z
  Eigen::Vector3d left = Eigen::Vector3d::UnitY();   // up x tangent
  double radius_m = 0.0;       // pipe inner radius; 0 for a flat floor
  double kappa_g = 0.0;        // turn rate of the floor line about `up`, rad per floor metre
  double floor_scale = 1.0;    // floor metres per chainage metre
  bool in_turn = false;        // on a bend or a junction turn (wheel slip applies)
};

// Where a robot touches the floor at (s, lateral y), and the floor's frame there.
struct FloorContact {
  Eigen::Vector3d point;
  Eigen::Vector3d normal;   // into the free space (towards the pipe axis)
  Eigen::Vector3d forward;  // along the route
  Eigen::Vector3d lateral;  // left, in the floor's tangent plane
};

// A robot standing on the floor at contact f facing along the route, its body origin
// axle_height_m above the floor (the frame the robots and sensors use).
Pose3 PoseOnFloor(const FloorContact& f, double axle_height_m);

class RoutePath {
 public:
  static RoutePath FromWorld(const World& world);
  RoutePath() = default;
  RoutePath(const RoutePath& other) : samples_(other.samples_) {}
  RoutePath(RoutePath&& other) noexcept : samples_(std::move(other.samples_)) {}
  RoutePath& operator=(const RoutePath& other) {
    samples_ = other.samples_;
    hint_.store(0, std::memory_order_relaxed);
    return *this;
  }
  RoutePath& operator=(RoutePath&& other) noexcept {
    samples_ = std::move(other.samples_);
    hint_.store(0, std::memory_order_relaxed);
    return *this;
  }

  double Length() const { return samples_.back().s_m; }
  bool Flat() const { return samples_.front().radius_m == 0.0; }
  PathPoint At(double s_m) const;
  FloorContact Floor(double s_m, double lateral_m) const;
  // Chainage of the point on the path nearest to world_p, searched within +-window of hint.
  double Project(const Eigen::Vector3d& world_p, double s_hint, double window_m) const;
  const std::vector<PathPoint>& Samples() const { return samples_; }

 private:
  std::size_t Interval(double s_m) const;
  void Finish();

  std::vector<PathPoint> samples_;
  // Where the last lookup landed (lookups come in runs along the path). Atomic: the path is
  // shared by threads (the simulator and a run's evaluation); a stale hint only costs a search.
  mutable std::atomic<std::size_t> hint_{0};
};

}  // namespace pipeslam
