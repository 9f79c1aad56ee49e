#include "mapping/voxel_map.h"

#include <cmath>
#include <stdexcept>

namespace pipeslam {

VoxelMap::VoxelMap(double voxel_m) : voxel_m_(voxel_m) {
  if (!(voxel_m > 0.0)) throw std::invalid_argument("voxel size must be positive");
}

std::uint64_t VoxelMap::Key(const Eigen::Vector3f& p) const {
  // 21 bits per axis, offset to be non-negative: +-2^20 voxels (+-52 km at 5 cm).
  const auto axis = [&](float v) {
    const auto i = static_cast<std::int64_t>(std::floor(v / voxel_m_)) + (1 << 20);
    return static_cast<std::uint64_t>(i) & ((1u << 21) - 1);
  };
  return axis(p.x()) | (axis(p.y()) << 21) | (axis(p.z()) << 42);
}

bool VoxelMap::Insert(const Eigen::Vector3f& p) {
  Cell& c = cells_[Key(p)];
  c.sum += p.cast<double>();
  return ++c.count == 1;
}

std::vector<Eigen::Vector3f> VoxelMap::Points() const {
  std::vector<Eigen::Vector3f> out;
  out.reserve(cells_.size());
  for (const auto& [key, c] : cells_) out.push_back((c.sum / c.count).cast<float>());
  return out;
}

}  // namespace pipeslam
