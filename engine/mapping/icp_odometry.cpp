#include "mapping/icp_odometry.h"

#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <deque>

#include "mapping/scan_projection.h"

namespace pipeslam {

struct IcpOdometry::Impl {
  RobotCalibration calibration;
  IcpSettings settings;
  Pose3 pose;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // local frame for float precision
  std::deque<pcl::PointCloud<pcl::PointNormal>> map_scans;
  std::vector<IcpFrame> frames;

  pcl::PointCloud<pcl::PointXYZ>::Ptr Downsample(const std::vector<Eigen::Vector3f>& body_points) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr raw(new pcl::PointCloud<pcl::PointXYZ>);
    raw->reserve(body_points.size());
    for (const auto& p : body_points) raw->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    pcl::PointCloud<pcl::PointXYZ>::Ptr out(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    const float v = static_cast<float>(settings.scan_voxel_m);
    grid.setLeafSize(v, v, v);
    grid.setInputCloud(raw);
    grid.filter(*out);
    return out;
  }

  // The registered sweep with normals (in the local frame), oriented towards the sensor.
  void AddToMap(const pcl::PointCloud<pcl::PointXYZ>& body_cloud, const Pose3& local_pose) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr world(new pcl::PointCloud<pcl::PointXYZ>);
    const Eigen::Matrix3f R = local_pose.world_q_body.toRotationMatrix().cast<float>();
    const Eigen::Vector3f t = local_pose.world_p_body.cast<float>();
    for (const auto& p : body_cloud) {
      const Eigen::Vector3f w = R * p.getVector3fMap() + t;
      world->push_back(pcl::PointXYZ(w.x(), w.y(), w.z()));
    }
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(world);
    ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setKSearch(settings.normal_neighbours);
    const Eigen::Vector3f sensor = t + R * calibration.body_p_lidar.cast<float>();
    ne.setViewPoint(sensor.x(), sensor.y(), sensor.z());
    pcl::PointCloud<pcl::Normal> normals;
    ne.compute(normals);
    pcl::PointCloud<pcl::PointNormal> scan;
    for (std::size_t i = 0; i < world->size(); ++i) {
      if (!std::isfinite(normals[i].normal_x)) continue;
      pcl::PointNormal pn;
      pn.x = (*world)[i].x;
      pn.y = (*world)[i].y;
      pn.z = (*world)[i].z;
      pn.normal_x = normals[i].normal_x;
      pn.normal_y = normals[i].normal_y;
      pn.normal_z = normals[i].normal_z;
      scan.push_back(pn);
    }
    map_scans.push_back(std::move(scan));
    while (static_cast<int>(map_scans.size()) > settings.map_scans) map_scans.pop_front();
  }
};

IcpOdometry::IcpOdometry(const RobotCalibration& calibration, const IcpSettings& settings,
                         const StampedPose& initial)
    : impl_(std::make_unique<Impl>()) {
  impl_->calibration = calibration;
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
  for (const auto& p : ScanInSensorFrame(scan, m.calibration, m.settings.max_range_m)) {
    body.push_back(p + m.calibration.body_p_lidar.cast<float>());
  }
  const auto cloud = m.Downsample(body);
  IcpFrame frame;
  frame.stamp_s = scan.stamp_s;
  if (!m.map_scans.empty() && !cloud->empty()) {
    pcl::PointCloud<pcl::PointNormal>::Ptr map(new pcl::PointCloud<pcl::PointNormal>);
    for (const auto& s : m.map_scans) *map += s;
    pcl::KdTreeFLANN<pcl::PointNormal> tree;
    tree.setInputCloud(map);
    std::vector<int> index(1);
    std::vector<float> dist2(1);
    const float max2 = static_cast<float>(m.settings.max_correspondence_m * m.settings.max_correspondence_m);
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    for (int it = 0; it < m.settings.max_iterations; ++it) {
      const Eigen::Matrix3d R = m.pose.world_q_body.toRotationMatrix();
      H.setZero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      int n = 0;
      for (const auto& p : *cloud) {
        const Eigen::Vector3d w = R * p.getVector3fMap().cast<double>() + m.pose.world_p_body;
        pcl::PointNormal query;
        query.x = static_cast<float>(w.x());
        query.y = static_cast<float>(w.y());
        query.z = static_cast<float>(w.z());
        if (tree.nearestKSearch(query, 1, index, dist2) < 1 || dist2[0] > max2) continue;
        const auto& q = (*map)[index[0]];
        const Eigen::Vector3d qn(q.normal_x, q.normal_y, q.normal_z);
        const double r = qn.dot(w - Eigen::Vector3d(q.x, q.y, q.z));
        // r(delta) = n . (exp(dtheta) w + dt - q): J = [ (w x n)^T, n^T ]
        Eigen::Matrix<double, 6, 1> J;
        J << w.cross(qn), qn;
        H += J * J.transpose();
        g += J * r;
        ++n;
      }
      frame.correspondences = n;
      frame.iterations = it + 1;
      if (n < 10) break;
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
  m.AddToMap(*cloud, m.pose);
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
