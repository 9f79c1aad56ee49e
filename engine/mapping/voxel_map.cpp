#include "mapping/voxel_map.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pipeslam {
namespace {

constexpr int kAxisBits = 21;  // +-2^20 voxels per axis (+-52 km at 5 cm)
constexpr std::int64_t kAxisOffset = std::int64_t{1} << (kAxisBits - 1);
constexpr std::uint64_t kAxisMask = (std::uint64_t{1} << kAxisBits) - 1;

// A 64-bit finaliser (MurmurHash3's fmix64): neighbouring voxels land far apart.
std::uint64_t Mix(std::uint64_t k) {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdULL;
  k ^= k >> 33;
  k *= 0xc4ceb9fe1a85ec53ULL;
  k ^= k >> 33;
  return k;
}

}  // namespace

VoxelMap::VoxelMap(double voxel_m) : voxel_m_(voxel_m) {
  if (!(voxel_m > 0.0)) throw std::invalid_argument("voxel size must be positive");
  slots_.resize(1024);
}

// Where a key's probe starts: voxels of one 4x4x4 block share a run of 64 slots (a sweep's
// consecutive points fall in neighbouring voxels, so they touch few cache lines), and blocks
// are spread over the table by the hash.
std::size_t VoxelMap::Home(std::uint64_t key) const {
  std::uint64_t block = 0, within = 0;
  for (int a = 0; a < 3; ++a) {
    const std::uint64_t c = (key >> (kAxisBits * a)) & kAxisMask;
    block |= (c >> 2) << (kAxisBits * a);
    within |= (c & 3) << (2 * a);
  }
  const std::size_t mask = slots_.size() - 1;
  return ((Mix(block) << 6) | within) & mask;
}

std::uint64_t VoxelMap::Key(const Eigen::Vector3f& p, std::int64_t* cell) const {
  std::uint64_t key = 0;
  for (int a = 0; a < 3; ++a) {
    cell[a] = static_cast<std::int64_t>(std::floor(p[a] / voxel_m_));
    key |= (static_cast<std::uint64_t>(cell[a] + kAxisOffset) & kAxisMask) << (kAxisBits * a);
  }
  return key;
}

bool VoxelMap::InsertKeyed(std::uint64_t key, std::size_t home, const std::int64_t* cell,
                           const Eigen::Vector3f& p) {
  const std::size_t mask = slots_.size() - 1;
  std::size_t i = home;
  while (slots_[i].key != key && slots_[i].key != kEmpty) i = (i + 1) & mask;
  Slot& s = slots_[i];
  const bool opened = s.key == kEmpty;
  if (opened) s.key = key;
  for (int a = 0; a < 3; ++a) {
    s.sum[a] += static_cast<float>(static_cast<double>(p[a]) - static_cast<double>(cell[a]) * voxel_m_);
  }
  ++s.count;
  if (opened && ++size_ * 4 > slots_.size() * 3) Grow();
  return opened;
}

bool VoxelMap::Insert(const Eigen::Vector3f& p) {
  std::int64_t cell[3];
  const std::uint64_t key = Key(p, cell);
  return InsertKeyed(key, Home(key), cell, p);
}

void VoxelMap::InsertAll(const std::vector<Eigen::Vector3f>& points,
                         std::vector<std::uint8_t>* opened) {
  // A ring of the next kAhead points' keys and home slots, each slot prefetched when its point
  // enters the ring; a home computed before the table grew is computed again.
  constexpr std::size_t kAhead = 16;
  struct Pending {
    std::uint64_t key;
    std::int64_t cell[3];
    std::size_t home, table;
  };
  Pending ring[kAhead];
  const auto enter = [&](std::size_t j) {
    Pending& q = ring[j % kAhead];
    q.key = Key(points[j], q.cell);
    q.home = Home(q.key);
    q.table = slots_.size();
    __builtin_prefetch(&slots_[q.home]);
  };
  opened->assign(points.size(), 0);
  const std::size_t n = points.size();
  for (std::size_t j = 0; j < std::min(n, kAhead); ++j) enter(j);
  for (std::size_t j = 0; j < n; ++j) {
    Pending& q = ring[j % kAhead];
    if (q.table != slots_.size()) q.home = Home(q.key);
    (*opened)[j] = InsertKeyed(q.key, q.home, q.cell, points[j]);
    if (j + kAhead < n) enter(j + kAhead);
  }
}

void VoxelMap::Grow() {
  std::vector<Slot> old(slots_.size() * 2);
  old.swap(slots_);
  const std::size_t mask = slots_.size() - 1;
  for (const Slot& s : old) {
    if (s.key == kEmpty) continue;
    std::size_t i = Home(s.key);
    while (slots_[i].key != kEmpty) i = (i + 1) & mask;
    slots_[i] = s;
  }
}

std::vector<Eigen::Vector3f> VoxelMap::Points() const {
  std::vector<Eigen::Vector3f> out;
  out.reserve(size_);
  for (const Slot& s : slots_) {
    if (s.key == kEmpty) continue;
    Eigen::Vector3f centroid;
    for (int a = 0; a < 3; ++a) {
      const std::int64_t cell = static_cast<std::int64_t>((s.key >> (kAxisBits * a)) & kAxisMask) - kAxisOffset;
      centroid[a] = static_cast<float>(static_cast<double>(cell) * voxel_m_ + s.sum[a] / s.count);
    }
    out.push_back(centroid);
  }
  return out;
}

}  // namespace pipeslam
