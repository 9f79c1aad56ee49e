// Plain data shared by the simulator, the recording and the engine. Frames: W is the world
// (ENU, metres, z up), B a robot's body (x forward, y left, z up, origin at the axle centre).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace pipeslam {

enum class RobotId : std::uint8_t { kLeader = 0, kFollower = 1, kBaseline = 2 };
constexpr int kRobotCount = 3;
const char* RobotName(RobotId id);

struct Pose3 {
  Eigen::Vector3d world_p_body = Eigen::Vector3d::Zero();
  Eigen::Quaterniond world_q_body = Eigen::Quaterniond::Identity();

  Eigen::Isometry3d Matrix() const;
  Eigen::Vector3d ToWorld(const Eigen::Vector3d& body_p) const;
  Eigen::Vector3d ToBody(const Eigen::Vector3d& world_p) const;
};

struct StampedPose {
  double stamp_s = 0.0;
  Pose3 pose;
};
// The pose at stamp_s between a and b: linear in position, slerp in rotation (b when they share
// a stamp).
Pose3 InterpolateBetween(const StampedPose& a, const StampedPose& b, double stamp_s);

// One IMU sample, body frame. Specific force includes gravity (a resting IMU reads +g up).
// Stored as float like real IMU drivers publish; the engine sees exactly the recorded values.
struct ImuSample {
  double stamp_s = 0.0;
  Eigen::Vector3f gyro_rad_s = Eigen::Vector3f::Zero();
  Eigen::Vector3f accel_m_s2 = Eigen::Vector3f::Zero();
  // Some IMUs (and Gazebo's IMU plugin) also report the body's orientation in the world.
  bool has_orientation = false;
  Eigen::Quaternionf world_q_body = Eigen::Quaternionf::Identity();
  // The sensor's output resolution when it reports 16-bit counts (each value is then
  // ImuCountValue(count, lsb)); 0 when its output is continuous.
  float gyro_lsb_rad_s = 0.0f;
  float accel_lsb_m_s2 = 0.0f;
};

// A 16-bit output register: the value nearest `value` in steps of `lsb`, saturated at the
// register's range. ImuCountValue gives the float an IMU driver publishes for a count; the
// recording stores the count and reads it back through the same function, so the two agree to
// the bit.
std::int16_t ImuCount(double value, float lsb);
inline float ImuCountValue(std::int16_t count, float lsb) {
  return static_cast<float>(count) * lsb;
}

// Cumulative quadrature counts of the two wheel encoders since power-up.
struct WheelTicks {
  double stamp_s = 0.0;
  std::int64_t left_ticks = 0;
  std::int64_t right_ticks = 0;
};

// Ultrasonic range from the Leader's pan-head transducer to the Follower's body surface.
struct RangeReading {
  double stamp_s = 0.0;
  float range_m = 0.0f;
  float pan_rad = 0.0f;  // pan-head angle when the echo was taken (eq. 3 sign convention)
};

// A position fix in the world frame (the mission's local ENU tangent plane).
struct GpsFix {
  double stamp_s = 0.0;
  Eigen::Vector3d world_p_antenna = Eigen::Vector3d::Zero();
  float sigma_horizontal_m = 0.0f;
  float sigma_vertical_m = 0.0f;
};

// A 16-line spinning LiDAR sweep as a range image: rows are channels (elevation ascending),
// columns azimuth steps. Units of 2 mm as the VLP-16 packet reports them; 0 = no return.
// Column c was fired at stamp_s + c * column_period_s.
struct LidarScan {
  double stamp_s = 0.0;
  double column_period_s = 0.0;
  int channels = 0;
  int columns = 0;
  std::vector<std::uint16_t> range_2mm;  // channels * columns, row-major by channel
};

// A message heard over the robots' broadcast link (what was delivered, when).
struct BroadcastMessage {
  double sent_s = 0.0;
  double received_s = 0.0;
  RobotId from = RobotId::kLeader;
  std::uint8_t kind = 0;  // BroadcastKind
  std::uint32_t sequence = 0;
  Pose3 pose;             // sender's estimated pose (kPose)
  std::uint8_t stage = 0; // creep stage (kStage)
  float range_m = 0.0f;   // relayed ultrasonic range (kRange)
};

// The creep cycle's stage as the Leader's coordinator decides it (paper, section 2.2).
enum class CreepStage : std::uint8_t { kStartup = 0, kExtend = 1, kContract = 2, kDone = 3 };
const char* CreepStageName(CreepStage stage);

struct StageEvent {
  double stamp_s = 0.0;
  CreepStage stage = CreepStage::kStartup;
  // The mover of this stage (Leader while extending, Follower while contracting); the other
  // robot is the stationary reference.
};

enum class BroadcastKind : std::uint8_t { kPose = 1, kStage = 2, kRange = 3 };

}  // namespace pipeslam
