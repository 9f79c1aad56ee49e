#include "mapping/map_builder.h"

#include <octomap/OcTree.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "core/atomic_file.h"
#include "core/thread_priority.h"
#include "mapping/scan_projection.h"
#include "mapping/voxel_map.h"

namespace pipeslam {

struct MapBuilder::Impl {
  RobotCalibration calibration;
  std::optional<LidarBeamTable> beams;  // of calibration.lidar
  MapSettings settings;
  std::vector<MapListener*> listeners;
  std::function<void(const LidarScan&, const Eigen::Quaterniond&)> scan_tap;
  std::vector<LidarScan> scans;
  std::vector<std::pair<double, double>> added_spans;  // of every sweep AddScan() was given
  long scans_mapped = 0;
  std::unique_ptr<VoxelMap> cloud;
  std::vector<std::uint8_t> opened;  // per point of the sweep being mapped (VoxelMap::InsertAll)
  std::vector<std::uint8_t> worker_opened;  // the same, for the thread's voxel inserts
  double seconds = 0.0;
  double projection_s = 0.0, voxel_s = 0.0;

  // The OctoMap is updated on a thread of its own: its free-space ray casting is most of the
  // map's cost. The caller's thread projects each sweep once, queues the points and goes on with
  // the next sweeps; everything that reads the tree drains the queue first. By default the
  // thread works only in a rebuild (MapSettings::octomap_while_running), which the mission
  // waits for: it keeps the normal priority (the ICP peer, beside the missions, is the
  // background thread).
  //
  // A rebuild without an OctoMap (the baseline's map) gives the thread its voxel map instead:
  // the caller reads and projects the sweeps while the thread inserts them, in their order, so
  // the table is the one the caller would have made.
  struct OctomapJob {
    std::vector<Eigen::Vector3f> points;
    Eigen::Vector3d origin;
    bool voxels = false;  // into the voxel map, not the OctoMap
  };
  static constexpr std::size_t kMaxQueued = 8;  // sweeps (~0.35 MB each) waiting for the tree
  static constexpr int kSettleEvery = 100;
  std::unique_ptr<octomap::OcTree> octree;      // touched by the worker only, unless drained
  int unsettled_inserts = 0;
  double octomap_s = 0.0;                       // the worker's time, read when drained
  std::mutex mutex;
  std::condition_variable work_ready, work_done;
  std::deque<OctomapJob> queue;
  bool busy = false, stop = false;
  std::thread worker;
  bool rebuilding = false;  // within Rebuild() / RebuildFrom()

  Impl() : worker([this] { Work(); }) {}
  ~Impl() {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    work_ready.notify_all();
    worker.join();
  }

  void Work() {
    NameThisThread("octomap");
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      work_ready.wait(lock, [&] { return stop || !queue.empty(); });
      if (queue.empty()) return;  // stopping, nothing left
      OctomapJob job = std::move(queue.front());
      queue.pop_front();
      busy = true;
      lock.unlock();
      const auto t = std::chrono::steady_clock::now();
      if (job.voxels) {
        cloud->InsertAll(job.points, &worker_opened);
      } else {
        // One endpoint per OctoMap voxel (discretize): the free-space ray casting dominates.
        // Lazily: the inner nodes are brought up to date (and the tree pruned) every so often
        // and before the tree is read, not on every one of the sweep's ~10^5 cell updates.
        octomap::Pointcloud endpoints;
        endpoints.reserve(job.points.size());
        for (const Eigen::Vector3f& p : job.points) endpoints.push_back(p.x(), p.y(), p.z());
        const octomap::point3d origin(static_cast<float>(job.origin.x()),
                                      static_cast<float>(job.origin.y()),
                                      static_cast<float>(job.origin.z()));
        octree->insertPointCloud(endpoints, origin, settings.octomap_max_range_m, true, true);
        if (++unsettled_inserts >= kSettleEvery) Settle();
      }
      const double spent = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
      lock.lock();
      (job.voxels ? voxel_s : octomap_s) += spent;
      busy = false;
      work_done.notify_all();
    }
  }

  void Enqueue(OctomapJob job) {
    std::unique_lock<std::mutex> lock(mutex);
    work_done.wait(lock, [&] { return queue.size() < kMaxQueued; });
    queue.push_back(std::move(job));
    lock.unlock();
    work_ready.notify_one();
  }

  // Waits until the worker has inserted everything queued; the tree is the caller's after.
  void Drain() {
    std::unique_lock<std::mutex> lock(mutex);
    work_done.wait(lock, [&] { return queue.empty() && !busy; });
  }

  // Inner occupancy up to date and the tree pruned (free space along a pipe collapses).
  void Settle() {
    octree->updateInnerOccupancy();
    octree->prune();
    unsettled_inserts = 0;
  }

  // The tree ready to read: everything queued inserted, inner nodes up to date.
  void Finish() {
    Drain();
    if (unsettled_inserts > 0) Settle();
  }

  void Reset() {
    Drain();
    cloud = std::make_unique<VoxelMap>(settings.voxel_m);
    octree = std::make_unique<octomap::OcTree>(settings.octomap_resolution_m);
    scans_mapped = 0;
    unsettled_inserts = 0;
  }

  // Maps one scan; returns the increment (new voxels).
  MapIncrement Map(const LidarScan& scan, const std::function<Pose3(double)>& pose_at) {
    using Clock = std::chrono::steady_clock;
    const auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
    auto t = Clock::now();
    ProjectedScan projected = ProjectScan(scan, calibration, pose_at, settings.max_range_m, &*beams);
    projection_s += since(t);
    MapIncrement inc;
    inc.stamp_s = scan.stamp_s;
    inc.scan_index = scans_mapped;
    const bool octomap =
        settings.octomap_every_n_scans > 0 && (rebuilding || settings.octomap_while_running);
    if (rebuilding && !octomap) {  // nothing reads a rebuild's increments
      Enqueue({std::move(projected.points), projected.origin, true});
      ++scans_mapped;
      return inc;
    }
    t = Clock::now();
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
    Eigen::Vector3f hi = -lo;
    cloud->InsertAll(projected.points, &opened);
    for (std::size_t i = 0; i < projected.points.size(); ++i) {
      if (!opened[i]) continue;
      const Eigen::Vector3f& p = projected.points[i];
      inc.new_points.push_back(p);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    if (!inc.new_points.empty()) {
      inc.region_min = lo;
      inc.region_max = hi;
    }
    voxel_s += since(t);
    if (octomap && scans_mapped % settings.octomap_every_n_scans == 0) {
      Enqueue({std::move(projected.points), projected.origin});
    }
    ++scans_mapped;
    inc.total_points = cloud->Size();
    return inc;
  }

  pcl::PointCloud<pcl::PointXYZ> PclCloud() const {
    pcl::PointCloud<pcl::PointXYZ> out;
    const auto points = cloud->Points();
    out.reserve(points.size());
    for (const auto& p : points) out.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    out.width = static_cast<std::uint32_t>(out.size());
    out.height = 1;
    return out;
  }
};

namespace {

// Marks a rebuild for its duration (also when reading its sweeps throws).
struct RebuildScope {
  explicit RebuildScope(bool& flag) : flag_(flag) { flag_ = true; }
  ~RebuildScope() { flag_ = false; }
  RebuildScope(const RebuildScope&) = delete;
  RebuildScope& operator=(const RebuildScope&) = delete;
  bool& flag_;
};

std::filesystem::path TempFor(const std::filesystem::path& path) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  return path.string() + ".tmp." + std::to_string(::getpid());
}

void Commit(const std::filesystem::path& temp, const std::filesystem::path& path, bool ok,
            const std::string& why = "") {
  std::error_code ec;
  if (!ok) {
    std::filesystem::remove(temp, ec);
    throw std::runtime_error(path.string() + ": could not be written" + (why.empty() ? "" : " (" + why + ")"));
  }
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    throw std::runtime_error(path.string() + ": could not be renamed into place: " + ec.message());
  }
}

// PCL reports some failures by its return code and others (fallocate on a full disk or past
// the file-size limit) by throwing a message that names no file: both become our error.
template <typename Save>
void CommitPcl(const std::filesystem::path& temp, const std::filesystem::path& path, Save save) {
  bool ok = false;
  std::string why;
  try {
    ok = save() == 0;
  } catch (const std::exception& e) {
    why = e.what();
  }
  Commit(temp, path, ok, why);
}

}  // namespace

MapBuilder::MapBuilder(const RobotCalibration& calibration, const MapSettings& settings)
    : impl_(std::make_unique<Impl>()) {
  impl_->calibration = calibration;
  impl_->beams.emplace(calibration.lidar);
  impl_->settings = settings;
  impl_->Reset();
}

MapBuilder::~MapBuilder() = default;

void MapBuilder::AddListener(MapListener* listener) { impl_->listeners.push_back(listener); }

void MapBuilder::SetScanTap(std::function<void(const LidarScan&, const Eigen::Quaterniond&)> tap) {
  impl_->scan_tap = std::move(tap);
}

void MapBuilder::AddScan(const LidarScan& scan, const std::function<Pose3(double)>& pose_at,
                         const Eigen::Quaterniond* gyro_attitude) {
  if (impl_->scan_tap) impl_->scan_tap(scan, gyro_attitude ? *gyro_attitude : Eigen::Quaterniond::Identity());
  const auto t0 = std::chrono::steady_clock::now();
  impl_->added_spans.emplace_back(scan.stamp_s, scan.stamp_s + scan.columns * scan.column_period_s);
  if (impl_->settings.keep_scans) {
    impl_->scans.push_back(scan);
  }
  if (!impl_->settings.map_while_running) {
    impl_->seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return;
  }
  const MapIncrement inc = impl_->Map(scan, pose_at);
  impl_->seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (MapListener* l : impl_->listeners) l->OnMapIncrement(inc);
}

void MapBuilder::DropMap() { impl_->Reset(); }

void MapBuilder::Rebuild(const std::function<Pose3(double)>& pose_at) {
  if (!impl_->settings.keep_scans) throw std::logic_error("Rebuild() needs keep_scans");
  const auto t0 = std::chrono::steady_clock::now();
  impl_->Reset();
  const RebuildScope scope(impl_->rebuilding);
  for (const LidarScan& scan : impl_->scans) impl_->Map(scan, pose_at);
  impl_->Finish();
  impl_->seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void MapBuilder::RebuildFrom(const std::function<void(const std::function<void(const LidarScan&)>&)>& scans,
                             const std::function<Pose3(double)>& pose_at) {
  const auto t0 = std::chrono::steady_clock::now();
  impl_->Reset();
  const RebuildScope scope(impl_->rebuilding);
  // Only the sweeps AddScan() was given (a feed may have passed over some), in their order.
  std::size_t next = 0;
  const std::vector<std::pair<double, double>>& added = impl_->added_spans;
  scans([&](const LidarScan& scan) {
    if (next >= added.size() || scan.stamp_s != added[next].first) return;
    ++next;
    impl_->Map(scan, pose_at);
  });
  impl_->Finish();
  impl_->seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<Eigen::Vector3f> MapBuilder::Points() const { return impl_->cloud->Points(); }

const std::vector<LidarScan>& MapBuilder::Scans() const { return impl_->scans; }

const std::vector<std::pair<double, double>>& MapBuilder::SweepSpans() const {
  return impl_->added_spans;
}

double MapBuilder::Seconds() const { return impl_->seconds; }

MapStats MapBuilder::Stats() const {
  impl_->Finish();
  MapStats s;
  s.scans = impl_->scans_mapped;
  s.points = impl_->cloud->Size();
  s.seconds = impl_->seconds;
  s.projection_s = impl_->projection_s;
  s.voxel_s = impl_->voxel_s;
  s.octomap_s = impl_->octomap_s;
  for (auto it = impl_->octree->begin_leafs(); it != impl_->octree->end_leafs(); ++it) {
    if (impl_->octree->isNodeOccupied(*it)) {
      ++s.octomap_occupied_leaves;
    } else {
      ++s.octomap_free_leaves;
    }
  }
  return s;
}

MapStats MapBuilder::ReadOctomapStats(const std::filesystem::path& path) {
  octomap::OcTree tree(0.1);
  if (!tree.readBinary(path.string())) {
    throw std::runtime_error(path.string() + ": not a readable OctoMap binary (.bt) file");
  }
  MapStats s;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (tree.isNodeOccupied(*it)) {
      ++s.octomap_occupied_leaves;
    } else {
      ++s.octomap_free_leaves;
    }
  }
  return s;
}

int MapBuilder::Occupancy(const Eigen::Vector3d& p) const {
  impl_->Finish();
  const octomap::OcTreeNode* node = impl_->octree->search(p.x(), p.y(), p.z());
  if (node == nullptr) return -1;
  return impl_->octree->isNodeOccupied(node) ? 1 : 0;
}

void MapBuilder::WritePcd(const std::filesystem::path& path) const {
  const auto cloud = impl_->PclCloud();
  if (cloud.empty()) {
    // PCL refuses to write an empty cloud; a map with no points yet is still a valid file.
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
    WriteFileAtomically(path,
                        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\n"
                        "SIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\n"
                        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n");
    return;
  }
  const auto temp = TempFor(path);
  CommitPcl(temp, path, [&] { return pcl::io::savePCDFileBinary(temp.string(), cloud); });
}

void MapBuilder::WritePly(const std::filesystem::path& path) const { WritePly(Points(), path); }

void MapBuilder::WritePly(const std::vector<Eigen::Vector3f>& points,
                          const std::filesystem::path& path) {
  // Written here: PCL's PLY writer does not check its stream, so a full disk left a truncated
  // file reported as written. Binary little-endian x y z floats, as PCL wrote them.
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment written by pipeslam\nelement vertex " +
      std::to_string(points.size()) +
      "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the PLY is written in host order");
  const std::size_t header = out.size();
  out.resize(header + points.size() * 3 * sizeof(float));
  char* at = out.data() + header;
  for (const auto& p : points) {
    const float xyz[3] = {p.x(), p.y(), p.z()};
    std::memcpy(at, xyz, sizeof(xyz));
    at += sizeof(xyz);
  }
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  WriteFileAtomically(path, out);
}

void MapBuilder::WriteOctomap(const std::filesystem::path& path) const {
  impl_->Finish();
  // The .bt layout octovis and OcTree::readBinary expect: the header lines, then the tree's
  // binary data. Written here rather than by writeBinary(), which prints progress to stderr.
  std::ostringstream out;
  out << "# Octomap OcTree binary file\n# written by pipeslam\nid " << impl_->octree->getTreeType()
      << "\nsize " << impl_->octree->size() << "\nres " << impl_->octree->getResolution()
      << "\ndata\n";
  impl_->octree->writeBinaryData(out);
  if (!out) throw std::runtime_error(path.string() + ": OctoMap could not be serialised");
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  WriteFileAtomically(path, out.str());
}

}  // namespace pipeslam
