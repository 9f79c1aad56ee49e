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

VoxelMap::Slot& VoxelMap::Probe(std::uint64_t key, std::size_t home, bool* opened) {
  const std::size_t mask = slots_.size() - 1;
  std::size_t i = home;
  while (slots_[i].key != key && slots_[i].key != kEmpty) i = (i + 1) & mask;
  Slot& s = slots_[i];
  *opened = s.key == kEmpty;
  if (*opened) s.key = key;
  return s;
}

void VoxelMap::Add(Slot& s, const std::int64_t* cell, const Eigen::Vector3f& p) const {
  for (int a = 0; a < 3; ++a) {
    s.sum[a] += static_cast<float>(static_cast<double>(p[a]) - static_cast<double>(cell[a]) * voxel_m_);
  }
  ++s.count;
}

void VoxelMap::Opened() {
  if (++size_ * 4 > slots_.size() * 3) Grow();
}

bool VoxelMap::InsertKeyed(std::uint64_t key, std::size_t home, const std::int64_t* cell,
                           const Eigen::Vector3f& p) {
  bool opened = false;
  Add(Probe(key, home, &opened), cell, p);
  if (opened) Opened();
  return opened;
}

bool VoxelMap::Insert(const Eigen::Vector3f& p) {
  std::int64_t cell[3];
  const std::uint64_t key = Key(p, cell);
  return InsertKeyed(key, Home(key), cell, p);
}

void VoxelMap::InsertAll(const std::vector<Eigen::Vector3f>& points,
                         std::vector<std::uint8_t>* opened) {
  const std::size_t n = points.size();
  opened->assign(n, 0);
  if (n == 0) return;
  // A sweep's points first gathered by voxel, in the order each voxel first appears: a ring of a
  // sweep lays some fifty points a millimetre apart into one 5 cm voxel of a pipe's wall, and the
  // table is then probed once per voxel, not once per point. A voxel's offsets are still added
  // in the points' order, and the voxels enter the table in the order one-by-one inserts would
  // open them, so the table (its sums, its layout, its growths) is theirs bit for bit.
  Grouping& g = grouping_;
  g.Reset(n);
  for (std::size_t j = 0; j < n; ++j) {
    std::int64_t cell[3];
    const std::uint64_t key = Key(points[j], cell);
    int group = g.last_group;
    if (group < 0 || g.groups[static_cast<std::size_t>(group)].key != key)
      group = g.Find(key, cell);
    g.Append(group, j);
  }
  // The groups' home slots prefetched a few groups ahead; a home computed before the table grew
  // is computed again.
  constexpr std::size_t kAhead = 8;
  const std::size_t groups = g.groups.size();
  const auto enter = [&](std::size_t k) {
    Grouping::Group& q = g.groups[k];
    q.home = Home(q.key);
    q.table = slots_.size();
    __builtin_prefetch(&slots_[q.home]);
  };
  for (std::size_t k = 0; k < std::min(groups, kAhead); ++k) enter(k);
  for (std::size_t k = 0; k < groups; ++k) {
    Grouping::Group& q = g.groups[k];
    if (q.table != slots_.size()) q.home = Home(q.key);
    bool opens = false;
    Slot& slot = Probe(q.key, q.home, &opens);
    for (std::int32_t j = q.first; j >= 0; j = g.next[static_cast<std::size_t>(j)])
      Add(slot, q.cell, points[static_cast<std::size_t>(j)]);
    (*opened)[static_cast<std::size_t>(q.first)] = opens;
    if (opens) Opened();  // may grow the table: the slot is not used after
    if (k + kAhead < groups) enter(k + kAhead);
  }
}

void VoxelMap::Grouping::Reset(std::size_t points) {
  groups.clear();
  next.assign(points, -1);
  std::size_t size = 64;
  while (size < 2 * points) size *= 2;
  index.assign(size, -1);
  last_group = -1;
}

int VoxelMap::Grouping::Find(std::uint64_t key, const std::int64_t* cell) {
  const std::size_t mask = index.size() - 1;
  std::size_t i = Mix(key) & mask;
  while (index[i] >= 0) {
    if (groups[static_cast<std::size_t>(index[i])].key == key) return last_group = index[i];
    i = (i + 1) & mask;
  }
  Group q;
  q.key = key;
  for (int a = 0; a < 3; ++a) q.cell[a] = cell[a];
  groups.push_back(q);
  index[i] = static_cast<std::int32_t>(groups.size() - 1);
  return last_group = index[i];
}

void VoxelMap::Grouping::Append(int group, std::size_t point) {
  Group& q = groups[static_cast<std::size_t>(group)];
  last_group = group;
  if (q.first < 0) {
    q.first = static_cast<std::int32_t>(point);
  } else {
    next[static_cast<std::size_t>(q.last)] = static_cast<std::int32_t>(point);
  }
  q.last = static_cast<std::int32_t>(point);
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
