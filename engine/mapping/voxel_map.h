// A voxel-filtered point map: every point falls into a cubic voxel and each occupied voxel
// keeps the centroid of its points. Insertion is O(1), so the map grows scan by scan.
//
// An open-addressing hash table (linear probing, power-of-two size, at most three quarters
// full): a kunming map holds ~9 million voxels and a sweep adds ~30 000 points, so the table's
// footprint and its cache misses are what the map costs (at most half full, a drifted baseline's
// map doubled into a table twice the size, held beside the one it grew from: the README's
// figures table has kunming's). Each slot keeps the voxel's key,
// its point count and the sum of the points' offsets from the voxel's corner (in float: the
// offsets are below one voxel, so the sum stays exact enough where world coordinates in
// float would not be, kilometres from the origin).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace pipeslam {

class VoxelMap {
 public:
  explicit VoxelMap(double voxel_m);
  // Adds a point; true if it opened a new voxel.
  bool Insert(const Eigen::Vector3f& p);
  // Adds the points in their order, as Insert one by one would (the same table, bit for bit),
  // with each slot fetched from memory a few points ahead of its insert: at kunming's millions
  // of voxels nearly every insert is a cache miss, and they then overlap. opened[i]: whether
  // points[i] opened a new voxel.
  void InsertAll(const std::vector<Eigen::Vector3f>& points, std::vector<std::uint8_t>* opened);
  std::vector<Eigen::Vector3f> Points() const;  // one centroid per voxel
  std::size_t Size() const { return size_; }
  std::size_t Slots() const { return slots_.size(); }  // the table's length (a power of two)

 private:
  struct Slot {
    std::uint64_t key = kEmpty;
    float sum[3] = {0.0f, 0.0f, 0.0f};  // of the offsets from the voxel's corner
    std::uint32_t count = 0;
  };
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};  // keys use 63 bits
  void Grow();
  std::size_t Home(std::uint64_t key) const;
  std::uint64_t Key(const Eigen::Vector3f& p, std::int64_t* cell) const;
  bool InsertKeyed(std::uint64_t key, std::size_t home, const std::int64_t* cell,
                   const Eigen::Vector3f& p);
  double voxel_m_;
  std::vector<Slot> slots_;
  std::size_t size_ = 0;
};

}  // namespace pipeslam
