// The Leader's map (paper, last step of section 2): each LiDAR sweep projected with the fused
// pose into a voxel-filtered point map and an OctoMap (occupied and free space, by casting every
// beam from the sensor). While the mission runs the online pose is used and every scan's new
// points are published to the listeners; at the end Rebuild() maps the same scans again with
// the smoothed trajectory. PCL and OctoMap stay behind this interface. The OctoMap is updated
// on a thread the builder owns; the other members are called from one thread.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "core/robot_calibration.h"
#include "core/types.h"
#include "mapping/map_increment.h"

namespace pipeslam {

struct MapSettings {
  double voxel_m = 0.05;             // point map resolution
  double max_range_m = 20.0;         // farther returns are sparse and magnify heading error
  double octomap_resolution_m = 0.1;
  double octomap_max_range_m = 6.0;  // beams longer than this update free space up to it only
  // Sweeps come every 0.5 m and see ~6 m of pipe each way: every third still observes each
  // cell from about 8 places. 0: no OctoMap.
  int octomap_every_n_scans = 3;
  // Whether AddScan() updates the OctoMap too. A run reads the tree only once the mission is
  // over, after Rebuild() (or RebuildFrom()) has made it again from the final poses, so the
  // tree of the online poses would be thrown away unread: by default only the rebuild makes
  // one, and its sweeps are the same every n-th as when both did.
  bool octomap_while_running = false;
  bool keep_scans = true;            // needed by Rebuild() (RebuildFrom() reads them again)
  // false: AddScan() maps nothing (nothing is published); the map exists once Rebuild() or
  // RebuildFrom() has run. For a map that is only wanted with the final poses (the baseline's).
  bool map_while_running = true;
};

struct MapStats {
  long scans = 0;
  std::size_t points = 0;
  std::size_t octomap_occupied_leaves = 0;
  std::size_t octomap_free_leaves = 0;
  double seconds = 0.0;  // wall time the callers spent in AddScan() and Rebuild()
  // By stage: projection and the voxel map in the caller's thread; the OctoMap on its own
  // thread (its time overlaps the callers' and is in `seconds` only where Rebuild() waited).
  // A rebuild without an OctoMap inserts its voxels on that thread instead, beside the caller's
  // projection.
  double projection_s = 0.0;
  double voxel_s = 0.0;
  double octomap_s = 0.0;
};

class MapBuilder {
 public:
  MapBuilder(const RobotCalibration& calibration, const MapSettings& settings);
  ~MapBuilder();
  MapBuilder(const MapBuilder&) = delete;
  MapBuilder& operator=(const MapBuilder&) = delete;

  void AddListener(MapListener* listener);
  // Told of every sweep AddScan() is given, with its gyro attitude (identity where none), before
  // it is mapped: the LiDAR-only peer registers them while the mission runs.
  void SetScanTap(std::function<void(const LidarScan&, const Eigen::Quaterniond&)> tap);
  // pose_at(t): the body pose the map should use at time t within the sweep.
  // gyro_attitude: the robot's gyro-only attitude at the sweep's start, kept with the scan.
  void AddScan(const LidarScan& scan, const std::function<Pose3(double)>& pose_at,
               const Eigen::Quaterniond* gyro_attitude = nullptr);
  // Maps every kept scan again with new poses (publishes nothing).
  void Rebuild(const std::function<Pose3(double)>& pose_at);
  // The same from sweeps read again in their order (scans calls its argument once per sweep):
  // a mission's recording, so that its sweeps need not be held in memory.
  void RebuildFrom(const std::function<void(const std::function<void(const LidarScan&)>&)>& scans,
                   const std::function<Pose3(double)>& pose_at);

  // Frees the map made while the mission ran (its points, voxels and OctoMap), keeping what a
  // rebuild needs (the sweeps' stamps, the kept scans). For the time between a mission's end and
  // its rebuild, which starts from nothing anyway: a kunming map's voxel table is 0.4 GB, held
  // through the mission-end smoothing otherwise.
  void DropMap();
  std::vector<Eigen::Vector3f> Points() const;
  MapStats Stats() const;  // walks the OctoMap's leaves
  double Seconds() const;   // wall time spent projecting and inserting so far
  const std::vector<LidarScan>& Scans() const;
  // [first column's time, last column's end] of every sweep AddScan() was given, in order.
  const std::vector<std::pair<double, double>>& SweepSpans() const;

  // Written atomically (temporary file, then renamed). Throws std::runtime_error naming the file.
  void WritePcd(const std::filesystem::path& path) const;
  void WritePly(const std::filesystem::path& path) const;
  // The same file as WritePly of a map holding these points (a map's Points()), without the map.
  static void WritePly(const std::vector<Eigen::Vector3f>& points,
                       const std::filesystem::path& path);
  void WriteOctomap(const std::filesystem::path& path) const;
  // Reads a .bt file back (as octovis would): its occupied and free leaves. Throws
  // std::runtime_error naming the file if it is not a readable OctoMap.
  static MapStats ReadOctomapStats(const std::filesystem::path& path);
  // Occupancy query for tests: +1 occupied, 0 free, -1 unknown.
  int Occupancy(const Eigen::Vector3d& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pipeslam
