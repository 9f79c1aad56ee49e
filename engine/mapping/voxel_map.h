// A voxel-filtered point map: every point falls into a cubic voxel and each occupied voxel
// keeps the centroid of its points. Insertion is O(1), so the map grows scan by scan.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace pipeslam {

class VoxelMap {
 public:
  explicit VoxelMap(double voxel_m);
  // Adds a point; true if it opened a new voxel.
  bool Insert(const Eigen::Vector3f& p);
  std::vector<Eigen::Vector3f> Points() const;  // one centroid per voxel
  std::size_t Size() const { return cells_.size(); }
  double VoxelSize() const { return voxel_m_; }

 private:
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::uint32_t count = 0;
  };
  std::uint64_t Key(const Eigen::Vector3f& p) const;
  double voxel_m_;
  std::unordered_map<std::uint64_t, Cell> cells_;
};

}  // namespace pipeslam
