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
  // Adds the points as Insert one by one in their order would (the same table, bit for bit),
  // probing the table once per voxel of the points rather than once per point, with each slot
  // fetched from memory a few voxels ahead: at kunming's millions of voxels nearly every probe
  // is a cache miss, and they then overlap. opened[i]: whether points[i] opened a new voxel.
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
  // The key's slot, from its home on (claimed for the key if it was empty: *opened).
  Slot& Probe(std::uint64_t key, std::size_t home, bool* opened);
  // One point's offset from its voxel's corner added to the voxel's slot.
  void Add(Slot& s, const std::int64_t* cell, const Eigen::Vector3f& p) const;
  // Counts a voxel just opened, growing the table once it is three quarters full.
  void Opened();
  // One sweep's points gathered by voxel (InsertAll): the voxels in the order they first
  // appear, each with its points chained in order. Kept between calls for its buffers.
  struct Grouping {
    struct Group {
      std::uint64_t key;
      std::int64_t cell[3];
      std::int32_t first = -1, last = -1;  // the chain's ends (points' indices)
      std::size_t home = 0, table = 0;     // the home slot, for a table of `table` slots
    };
    std::vector<Group> groups;
    std::vector<std::int32_t> next;   // per point: the next of its voxel's, or -1
    std::vector<std::int32_t> index;  // open addressing over keys: the group, or -1
    int last_group = -1;
    void Reset(std::size_t points);
    int Find(std::uint64_t key, const std::int64_t* cell);  // the key's group, new if need be
    void Append(int group, std::size_t point);
  };
  double voxel_m_;
  std::vector<Slot> slots_;
  std::size_t size_ = 0;
  Grouping grouping_;
};

}  // namespace pipeslam
