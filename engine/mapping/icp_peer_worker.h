// The LiDAR-only ICP peer fed while the mission runs: each sweep the map keeps is handed over
// (with its gyro attitude) and registered on a worker thread of its own, in the order given, so
// that the peer costs no wall time after the mission on a machine with a core to spare. The
// result is the same as registering the sweeps one after another once the mission is over.
#pragma once

#include <Eigen/Geometry>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "core/types.h"
#include "mapping/icp_odometry.h"

namespace pipeslam {

class IcpPeerWorker {
 public:
  IcpPeerWorker(const RobotCalibration& calibration, const IcpSettings& settings, const StampedPose& initial);
  ~IcpPeerWorker();  // stops the worker (what is queued is dropped)
  IcpPeerWorker(const IcpPeerWorker&) = delete;
  IcpPeerWorker& operator=(const IcpPeerWorker&) = delete;

  // The next sweep and the gyro's attitude at its start (copied; the caller keeps its own).
  void Push(const LidarScan& scan, const Eigen::Quaterniond& gyro_attitude);
  // Waits until every pushed sweep is registered and returns the odometry (valid while this
  // worker lives). Rethrows what the worker threw.
  const IcpOdometry& Finish();
  // Stops between sweeps; Finish() then returns what was registered.
  void Cancel();
  std::size_t Sweeps() const;
  double BusySeconds() const;  // wall time the worker spent registering

 private:
  void Loop();

  IcpOdometry icp_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::pair<LidarScan, Eigen::Quaterniond>> queue_;
  bool closed_ = false, cancelled_ = false;
  std::size_t sweeps_ = 0;
  double busy_s_ = 0.0;
  std::optional<Eigen::Quaterniond> last_attitude_;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace pipeslam
