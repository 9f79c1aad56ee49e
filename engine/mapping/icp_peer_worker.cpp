#include "mapping/icp_peer_worker.h"

#include <chrono>

#include "core/thread_priority.h"

namespace pipeslam {

IcpPeerWorker::IcpPeerWorker(const RobotCalibration& calibration, const IcpSettings& settings,
                             const StampedPose& initial)
    : icp_(calibration, settings, initial), thread_([this] { Loop(); }) {}

IcpPeerWorker::~IcpPeerWorker() {
  Cancel();
  if (thread_.joinable()) thread_.join();
}

void IcpPeerWorker::Push(const LidarScan& scan, const Eigen::Quaterniond& gyro_attitude) {
  {
    const std::lock_guard lock(mutex_);
    if (closed_ || cancelled_) return;
    queue_.emplace_back(scan, gyro_attitude);
  }
  wake_.notify_one();
}

void IcpPeerWorker::Loop() {
  NameThisThread("icp-peer");
  LowerThisThreadsPriority(kBackgroundNice);
  for (;;) {
    std::pair<LidarScan, Eigen::Quaterniond> next;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return cancelled_ || closed_ || !queue_.empty(); });
      if (cancelled_ || queue_.empty()) return;  // cancelled, or closed with nothing left
      next = std::move(queue_.front());
      queue_.pop_front();
    }
    const auto t0 = std::chrono::steady_clock::now();
    try {
      // The rotation since the previous sweep, from the gyro alone (the first sweep has none).
      const Eigen::Quaterniond turn =
          last_attitude_ ? Eigen::Quaterniond(last_attitude_->inverse() * next.second) : Eigen::Quaterniond::Identity();
      icp_.AddScan(next.first, &turn);
      last_attitude_ = next.second;
    } catch (...) {
      const std::lock_guard lock(mutex_);
      error_ = std::current_exception();
      cancelled_ = true;
      return;
    }
    const std::lock_guard lock(mutex_);
    busy_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++sweeps_;
  }
}

const IcpOdometry& IcpPeerWorker::Finish() {
  {
    const std::lock_guard lock(mutex_);
    closed_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  if (error_) std::rethrow_exception(error_);
  return icp_;
}

void IcpPeerWorker::Cancel() {
  {
    const std::lock_guard lock(mutex_);
    cancelled_ = true;
    queue_.clear();
  }
  wake_.notify_one();
}

std::size_t IcpPeerWorker::Sweeps() const {
  const std::lock_guard lock(mutex_);
  return sweeps_;
}

double IcpPeerWorker::BusySeconds() const {
  const std::lock_guard lock(mutex_);
  return busy_s_;
}

}  // namespace pipeslam
