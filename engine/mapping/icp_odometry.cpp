#include "mapping/icp_odometry.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <deque>
#include <optional>

#include "mapping/kd_tree.h"
#include "mapping/scan_projection.h"

namespace pipeslam {

struct IcpOdometry::Impl {
  RobotCalibration calibration;
  std::optional<LidarBeamTable> beams;  // of calibration.lidar
  IcpSettings settings;
  Pose3 pose;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // local frame for float precision
  struct MapScan {
    std::vector<Eigen::Vector3f> points, normals;
  };
  std::deque<MapScan> map_scans;
  std::vector<IcpFrame> frames;

  std::vector<Eigen::Vector3f> Downsample(const std::vector<Eigen::Vector3f>& body_points) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr raw(new pcl::PointCloud<pcl::PointXYZ>);
    raw->reserve(body_points.size());
    for (const auto& p : body_points) raw->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    pcl::PointCloud<pcl::PointXYZ> out;
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    const float v = static_cast<float>(settings.scan_voxel_m);
    grid.setLeafSize(v, v, v);
    grid.setInputCloud(raw);
    grid.filter(out);
    std::vector<Eigen::Vector3f> points;
    points.reserve(out.size());
    for (const auto& p : out) points.push_back(p.getVector3fMap());
    return points;
  }

  // The registered sweep with normals (in the local frame), oriented towards the sensor.
  void AddToMap(const std::vector<Eigen::Vector3f>& body_cloud, const Pose3& local_pose) {
    MapScan scan;
    const Eigen::Matrix3f R = local_pose.world_q_body.toRotationMatrix().cast<float>();
    const Eigen::Vector3f t = local_pose.world_p_body.cast<float>();
    std::vector<Eigen::Vector3f> world;
    world.reserve(body_cloud.size());
    for (const auto& p : body_cloud) world.push_back(R * p + t);
    const KdTree3f tree(world);
    const std::vector<Eigen::Vector3f> normals = EstimateNormals(world, tree, settings.normal_neighbours);
    const Eigen::Vector3f sensor = t + R * calibration.body_p_lidar.cast<float>();
    for (std::size_t i = 0; i < world.size(); ++i) {
      Eigen::Vector3f n = normals[i];
      if (!n.allFinite()) continue;
      if (n.dot(sensor - world[i]) < 0.0f) n = -n;
      scan.points.push_back(world[i]);
      scan.normals.push_back(n);
    }
    map_scans.push_back(std::move(scan));
    while (static_cast<int>(map_scans.size()) > settings.map_scans) map_scans.pop_front();
  }
};

IcpOdometry::IcpOdometry(const RobotCalibration& calibration, const IcpSettings& settings,
                         const StampedPose& initial)
    : impl_(std::make_unique<Impl>()) {
  impl_->calibration = calibration;
  impl_->beams.emplace(calibration.lidar);
  impl_->settings = settings;
  impl_->origin = initial.pose.world_p_body;
  impl_->pose = initial.pose;
  impl_->pose.world_p_body.setZero();  // kept in the local frame
}

IcpOdometry::~IcpOdometry() = default;

const IcpFrame& IcpOdometry::AddScan(const LidarScan& scan,
                                     const Eigen::Quaterniond* rotation_since_last) {
  Impl& m = *impl_;
  if (rotation_since_last) {
    m.pose.world_q_body = (m.pose.world_q_body * *rotation_since_last).normalized();
  }
  std::vector<Eigen::Vector3f> body;
  for (const auto& p : ScanInSensorFrame(scan, m.calibration, m.settings.max_range_m, &*m.beams)) {
    body.push_back(p + m.calibration.body_p_lidar.cast<float>());
  }
  const std::vector<Eigen::Vector3f> cloud = m.Downsample(body);
  IcpFrame frame;
  frame.stamp_s = scan.stamp_s;
  if (!m.map_scans.empty() && !cloud.empty()) {
    std::vector<Eigen::Vector3f> map_points, map_normals;
    for (const auto& s : m.map_scans) {
      map_points.insert(map_points.end(), s.points.begin(), s.points.end());
      map_normals.insert(map_normals.end(), s.normals.begin(), s.normals.end());
    }
    const KdTree3f tree(map_points);
    const auto max_distance = static_cast<float>(m.settings.max_correspondence_m);
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    double previous_cost = -1.0;
    for (int it = 0; it < m.settings.max_iterations; ++it) {
      const Eigen::Matrix3d R = m.pose.world_q_body.toRotationMatrix();
      H.setZero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      int n = 0;
      double cost = 0.0;
      for (const auto& p : cloud) {
        const Eigen::Vector3d w = R * p.cast<double>() + m.pose.world_p_body;
        const int j = tree.Nearest(w.cast<float>(), max_distance);
        if (j < 0) continue;
        const Eigen::Vector3d qn = map_normals[static_cast<std::size_t>(j)].cast<double>();
        const double r = qn.dot(w - map_points[static_cast<std::size_t>(j)].cast<double>());
        // r(delta) = n . (exp(dtheta) w + dt - q): J = [ (w x n)^T, n^T ]
        Eigen::Matrix<double, 6, 1> J;
        J << w.cross(qn), qn;
        H += J * J.transpose();
        g += J * r;
        cost += r * r;
        ++n;
      }
      frame.correspondences = n;
      frame.iterations = it + 1;
      if (n < 10) break;
      // A degenerate sweep (a pipe's straight: nothing holds the axis) has converged once an
      // iteration no longer lowers the mean squared residual: its steps slide along the axis
      // without changing it, and the step test below alone ran nearly every such sweep to
      // max_iterations. A well-constrained sweep keeps the step test.
      cost /= n;
      const double translation_min = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(
                                         H.bottomRightCorner<3, 3>() / n, Eigen::EigenvaluesOnly)
                                         .eigenvalues()[0];
      if (translation_min < kDegenerateBelow && previous_cost >= 0.0 &&
          previous_cost - cost <= m.settings.relative_cost_change * previous_cost) {
        break;
      }
      previous_cost = cost;
      // Levenberg damping keeps an unconstrained direction where it is instead of jumping.
      Eigen::Matrix<double, 6, 6> A = H;
      A.diagonal().array() += 1e-6 * H.diagonal().maxCoeff() + 1e-9;
      const Eigen::Matrix<double, 6, 1> delta = -A.ldlt().solve(g);
      const Eigen::Vector3d dtheta = delta.head<3>();
      const double angle = dtheta.norm();
      const Eigen::Quaterniond dq =
          angle > 1e-12 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, dtheta / angle))
                        : Eigen::Quaterniond::Identity();
      m.pose.world_q_body = (dq * m.pose.world_q_body).normalized();
      m.pose.world_p_body = dq * m.pose.world_p_body + delta.tail<3>();
      if (delta.tail<3>().norm() < 1e-4 && angle < 1e-5) break;
    }
    if (frame.correspondences > 0) {
      const Eigen::Matrix3d Htt = H.bottomRightCorner<3, 3>() / frame.correspondences;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(Htt);
      frame.translation_eigen_min = eig.eigenvalues()[0];
      frame.translation_eigen_max = eig.eigenvalues()[2];
      const Eigen::Vector3d x = m.pose.world_q_body * Eigen::Vector3d::UnitX();
      frame.information_along_body_x = x.dot(Htt * x);
      frame.degenerate = frame.translation_eigen_min < kDegenerateBelow;
    }
  }
  m.AddToMap(cloud, m.pose);
  frame.pose = m.pose;
  frame.pose.world_p_body += m.origin;
  m.frames.push_back(frame);
  return m.frames.back();
}

const std::vector<IcpFrame>& IcpOdometry::Frames() const { return impl_->frames; }

std::vector<StampedPose> IcpOdometry::Trajectory() const {
  std::vector<StampedPose> out;
  for (const auto& f : impl_->frames) out.push_back({f.stamp_s, f.pose});
  return out;
}

}  // namespace pipeslam
