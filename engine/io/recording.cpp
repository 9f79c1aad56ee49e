#include "io/recording.h"

#include <zlib.h>

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <vector>

#include "io/recording_blocks.h"

namespace pipeslam {
namespace {

constexpr char kMagic[8] = {'P', 'S', 'L', 'M', 'R', 'E', 'C', '\n'};
constexpr std::size_t kFlushBytes = 1 << 20;

template <typename T>
void Put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

void PutPose(std::string& out, const Pose3& p) {
  for (int i = 0; i < 3; ++i) Put(out, p.world_p_body[i]);
  Put(out, p.world_q_body.x());
  Put(out, p.world_q_body.y());
  Put(out, p.world_q_body.z());
  Put(out, p.world_q_body.w());
}

class Reader {
 public:
  Reader(const char* data, std::size_t size, const std::string& name, std::uint64_t offset = 0)
      : data_(data), size_(size), name_(name), offset_(offset) {}
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  Pose3 GetPose() {
    Pose3 p;
    for (int i = 0; i < 3; ++i) p.world_p_body[i] = Get<double>();
    const double x = Get<double>(), y = Get<double>(), z = Get<double>(), w = Get<double>();
    p.world_q_body = Eigen::Quaterniond(w, x, y, z);
    return p;
  }
  void Need(std::size_t n) const {
    if (pos_ + n > size_) Fail("truncated record");
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error(name_ + ": " + what + " at byte " + std::to_string(offset_ + pos_));
  }
  std::size_t Pos() const { return pos_; }
  void Seek(std::size_t p) { pos_ = p; }
  bool AtEnd() const { return pos_ >= size_; }
  const char* Here() const { return data_ + pos_; }

 private:
  const char* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  std::string name_;
  std::uint64_t offset_ = 0;
};

// An open recording, read in order; every size it declares is checked against what the file
// really holds before anything is allocated for it.
class RecordingFile {
 public:
  explicit RecordingFile(const std::filesystem::path& path) : name_(path.string()), in_(path, std::ios::binary) {
    if (!in_) throw std::runtime_error(name_ + ": cannot open recording");
    std::error_code ec;
    size_ = std::filesystem::file_size(path, ec);
    if (ec) throw std::runtime_error(name_ + ": cannot open recording (" + ec.message() + ")");
  }
  std::uint64_t Left() const { return size_ - pos_; }
  std::uint64_t Pos() const { return pos_; }
  const std::string& Name() const { return name_; }
  [[noreturn]] void Fail(const std::string& what, std::uint64_t at) const {
    throw std::runtime_error(name_ + ": " + what + " at byte " + std::to_string(at));
  }
  void Read(char* out, std::uint64_t n, const char* what) {
    if (n > Left()) Fail(std::string(what) + " runs past the end of the file (truncated)", pos_);
    in_.read(out, static_cast<std::streamsize>(n));
    if (!in_) Fail("read failed", pos_);
    pos_ += n;
  }
  template <typename T>
  T Get(const char* what) {
    T v;
    Read(reinterpret_cast<char*>(&v), sizeof(T), what);
    return v;
  }
  std::string Bytes(std::uint64_t n, const char* what) {
    if (n > Left()) Fail(std::string(what) + " of " + std::to_string(n) + " bytes runs past the end of the file", pos_);
    std::string out(static_cast<std::size_t>(n), '\0');
    Read(out.data(), n, what);
    return out;
  }

 private:
  std::string name_;
  std::ifstream in_;
  std::uint64_t size_ = 0, pos_ = 0;
};

// The header: magic, version, metadata (with its checksum from version 2 on).
std::string Header(RecordingFile& f, std::uint32_t* version_out) {
  if (f.Left() < sizeof(kMagic) + 8) throw std::runtime_error(f.Name() + ": too short for a recording");
  char magic[sizeof(kMagic)];
  f.Read(magic, sizeof(magic), "magic");
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    throw std::runtime_error(f.Name() + ": not a pipeslam recording (bad magic)");
  }
  const auto version = f.Get<std::uint32_t>("version");
  if (version < 1 || version > kRecordingVersion) {
    throw std::runtime_error(f.Name() + ": recording version " + std::to_string(version) +
                             " is not supported (this build reads versions 1 to " +
                             std::to_string(kRecordingVersion) + ")");
  }
  const std::uint64_t at = f.Pos();
  const auto n = f.Get<std::uint32_t>("metadata length");
  std::string json = f.Bytes(n, "metadata");
  if (version >= 2) {
    const auto crc = f.Get<std::uint32_t>("metadata checksum");
    if (crc != Crc32(json.data(), json.size())) f.Fail("metadata checksum mismatch (the file is damaged)", at);
  }
  *version_out = version;
  return json;
}

}  // namespace

std::uint32_t Crc32(const char* data, std::size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (size > 0) {
    const uInt n = static_cast<uInt>(std::min<std::size_t>(size, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(data), n);
    data += n;
    size -= n;
  }
  return static_cast<std::uint32_t>(crc);
}

RecordingWriter::RecordingWriter(const std::filesystem::path& path, const std::string& metadata)
    : file_(path) {
  std::string head(kMagic, sizeof(kMagic));
  Put(head, kRecordingVersion);
  Put(head, static_cast<std::uint32_t>(metadata.size()));
  head += metadata;
  Put(head, Crc32(metadata.data(), metadata.size()));
  file_.Write(head.data(), head.size());
}

void RecordingWriter::Begin(RecordType type, RobotId robot, std::uint32_t payload, double stamp) {
  Put(buffer_, static_cast<std::uint8_t>(type));
  Put(buffer_, static_cast<std::uint8_t>(robot));
  Put(buffer_, payload);
  Put(buffer_, stamp);
  ++records_;
}

void RecordingWriter::WriteBlock() {
  if (buffer_.empty()) return;
  const std::string stored = PackRecordBlock(buffer_, kRecordingVersion);
  std::string frame;
  Put(frame, static_cast<std::uint32_t>(stored.size()));
  Put(frame, Crc32(stored.data(), stored.size()));
  file_.Write(frame.data(), frame.size());
  file_.Write(stored.data(), stored.size());
  buffer_.clear();
}

void RecordingWriter::Flush() {
  if (buffer_.size() >= kFlushBytes) WriteBlock();
}

void RecordingWriter::OnTruth(RobotId robot, const StampedPose& pose) {
  Begin(RecordType::kTruth, robot, 7 * sizeof(double), pose.stamp_s);
  PutPose(buffer_, pose.pose);
  Flush();
}

namespace {

// A sample whose every value is a count of its resolution (the simulator's ADIS16448), as those
// counts; nothing when it reports an orientation or a value is not one exactly.
std::optional<std::array<std::int16_t, 6>> ImuCounts(const ImuSample& s) {
  if (s.has_orientation || !(s.gyro_lsb_rad_s > 0.0f) || !(s.accel_lsb_m_s2 > 0.0f))
    return std::nullopt;
  std::array<std::int16_t, 6> counts{};
  for (int i = 0; i < 6; ++i) {
    const float lsb = i < 3 ? s.gyro_lsb_rad_s : s.accel_lsb_m_s2;
    const float value = i < 3 ? s.gyro_rad_s[i] : s.accel_m_s2[i - 3];
    counts[i] = ImuCount(value, lsb);
    if (ImuCountValue(counts[i], lsb) != value) return std::nullopt;
  }
  return counts;
}

}  // namespace

void RecordingWriter::OnImu(RobotId robot, const ImuSample& s) {
  if (const auto counts = ImuCounts(s)) {
    Begin(RecordType::kImuCounts, robot, 2 * sizeof(float) + 6 * sizeof(std::int16_t), s.stamp_s);
    Put(buffer_, s.gyro_lsb_rad_s);
    Put(buffer_, s.accel_lsb_m_s2);
    for (std::int16_t c : *counts) Put(buffer_, c);
    Flush();
    return;
  }
  Begin(RecordType::kImu, robot, (s.has_orientation ? 10 : 6) * sizeof(float), s.stamp_s);
  for (int i = 0; i < 3; ++i) Put(buffer_, s.gyro_rad_s[i]);
  for (int i = 0; i < 3; ++i) Put(buffer_, s.accel_m_s2[i]);
  if (s.has_orientation) {
    const Eigen::Quaternionf& q = s.world_q_body;
    for (float v : {q.x(), q.y(), q.z(), q.w()}) Put(buffer_, v);
  }
  Flush();
}

void RecordingWriter::OnWheelTicks(RobotId robot, const WheelTicks& t) {
  Begin(RecordType::kWheelTicks, robot, 2 * sizeof(std::int64_t), t.stamp_s);
  Put(buffer_, t.left_ticks);
  Put(buffer_, t.right_ticks);
  Flush();
}

void RecordingWriter::OnRange(const RangeReading& r) {
  Begin(RecordType::kRange, RobotId::kLeader, 2 * sizeof(float), r.stamp_s);
  Put(buffer_, r.range_m);
  Put(buffer_, r.pan_rad);
  Flush();
}

void RecordingWriter::OnGps(RobotId robot, const GpsFix& f) {
  Begin(RecordType::kGps, robot, 3 * sizeof(double) + 2 * sizeof(float), f.stamp_s);
  for (int i = 0; i < 3; ++i) Put(buffer_, f.world_p_antenna[i]);
  Put(buffer_, f.sigma_horizontal_m);
  Put(buffer_, f.sigma_vertical_m);
  Flush();
}

void RecordingWriter::OnLidar(const LidarScan& s) {
  const std::uint32_t cells = static_cast<std::uint32_t>(s.range_2mm.size());
  Begin(RecordType::kLidar, RobotId::kLeader,
        sizeof(double) + 2 * sizeof(std::uint16_t) + cells * sizeof(std::uint16_t), s.stamp_s);
  Put(buffer_, s.column_period_s);
  Put(buffer_, static_cast<std::uint16_t>(s.channels));
  Put(buffer_, static_cast<std::uint16_t>(s.columns));
  buffer_.append(reinterpret_cast<const char*>(s.range_2mm.data()), cells * sizeof(std::uint16_t));
  Flush();
}

void RecordingWriter::OnBroadcast(RobotId to, const BroadcastMessage& m) {
  Begin(RecordType::kBroadcast, to,
        sizeof(double) + 2 + sizeof(std::uint32_t) + 7 * sizeof(double) + 1 + sizeof(float),
        m.received_s);
  Put(buffer_, m.sent_s);
  Put(buffer_, static_cast<std::uint8_t>(m.from));
  Put(buffer_, m.kind);
  Put(buffer_, m.sequence);
  PutPose(buffer_, m.pose);
  Put(buffer_, m.stage);
  Put(buffer_, m.range_m);
  Flush();
}

void RecordingWriter::OnStage(const StageEvent& e) {
  Begin(RecordType::kStage, RobotId::kLeader, 1, e.stamp_s);
  Put(buffer_, static_cast<std::uint8_t>(e.stage));
  Flush();
}

void RecordingWriter::Close() {
  WriteBlock();
  file_.Commit();
}

std::string ReadRecordingMetadata(const std::filesystem::path& path) {
  RecordingFile f(path);
  std::uint32_t version = 0;
  return Header(f, &version);
}

namespace {

// The records of one block (or of a whole version-1 file), `offset` being the block's place in
// the file for messages.
void ParseRecords(const char* data, std::size_t size, std::uint64_t offset, const std::string& name,
                  MeasurementSink& sink, const std::function<void(RobotId, const StampedPose&)>& truth,
                  ReplaySummary& summary) {
  Reader r(data, size, name, offset);
  while (!r.AtEnd()) {
    const auto type = static_cast<RecordType>(r.Get<std::uint8_t>());
    const auto robot_byte = r.Get<std::uint8_t>();
    if (robot_byte >= kRobotCount) r.Fail("bad robot id " + std::to_string(robot_byte));
    const auto robot = static_cast<RobotId>(robot_byte);
    const auto payload = r.Get<std::uint32_t>();
    const double stamp = r.Get<double>();
    const std::size_t end = r.Pos() + payload;
    r.Need(payload);
    switch (type) {
      case RecordType::kTruth: {
        StampedPose p{stamp, r.GetPose()};
        if (truth) truth(robot, p);
        break;
      }
      case RecordType::kImu: {
        ImuSample s;
        s.stamp_s = stamp;
        for (int i = 0; i < 3; ++i) s.gyro_rad_s[i] = r.Get<float>();
        for (int i = 0; i < 3; ++i) s.accel_m_s2[i] = r.Get<float>();
        if (payload == 10 * sizeof(float)) {
          float q[4];
          for (float& v : q) v = r.Get<float>();
          s.world_q_body = Eigen::Quaternionf(q[3], q[0], q[1], q[2]);
          s.has_orientation = true;
        }
        sink.OnImu(robot, s);
        break;
      }
      case RecordType::kImuCounts: {
        if (payload != 2 * sizeof(float) + 6 * sizeof(std::int16_t))
          r.Fail("IMU counts record size mismatch");
        ImuSample s;
        s.stamp_s = stamp;
        s.gyro_lsb_rad_s = r.Get<float>();
        s.accel_lsb_m_s2 = r.Get<float>();
        if (!(s.gyro_lsb_rad_s > 0.0f) || !(s.accel_lsb_m_s2 > 0.0f) ||
            !std::isfinite(s.gyro_lsb_rad_s) || !std::isfinite(s.accel_lsb_m_s2))
          r.Fail("IMU resolution not a positive number");
        for (int i = 0; i < 3; ++i)
          s.gyro_rad_s[i] = ImuCountValue(r.Get<std::int16_t>(), s.gyro_lsb_rad_s);
        for (int i = 0; i < 3; ++i)
          s.accel_m_s2[i] = ImuCountValue(r.Get<std::int16_t>(), s.accel_lsb_m_s2);
        sink.OnImu(robot, s);
        break;
      }
      case RecordType::kWheelTicks: {
        WheelTicks t;
        t.stamp_s = stamp;
        t.left_ticks = r.Get<std::int64_t>();
        t.right_ticks = r.Get<std::int64_t>();
        sink.OnWheelTicks(robot, t);
        break;
      }
      case RecordType::kRange: {
        RangeReading g;
        g.stamp_s = stamp;
        g.range_m = r.Get<float>();
        g.pan_rad = r.Get<float>();
        sink.OnRange(g);
        break;
      }
      case RecordType::kGps: {
        GpsFix f;
        f.stamp_s = stamp;
        for (int i = 0; i < 3; ++i) f.world_p_antenna[i] = r.Get<double>();
        f.sigma_horizontal_m = r.Get<float>();
        f.sigma_vertical_m = r.Get<float>();
        sink.OnGps(robot, f);
        break;
      }
      case RecordType::kLidar: {
        LidarScan s;
        s.stamp_s = stamp;
        s.column_period_s = r.Get<double>();
        s.channels = r.Get<std::uint16_t>();
        s.columns = r.Get<std::uint16_t>();
        const std::size_t cells = static_cast<std::size_t>(s.channels) * s.columns;
        if (end - r.Pos() != cells * sizeof(std::uint16_t)) r.Fail("LiDAR record size mismatch");
        s.range_2mm.resize(cells);
        std::memcpy(s.range_2mm.data(), r.Here(), cells * sizeof(std::uint16_t));
        r.Seek(end);
        sink.OnLidar(s);
        break;
      }
      case RecordType::kBroadcast: {
        BroadcastMessage m;
        m.received_s = stamp;
        m.sent_s = r.Get<double>();
        m.from = static_cast<RobotId>(r.Get<std::uint8_t>());
        m.kind = r.Get<std::uint8_t>();
        m.sequence = r.Get<std::uint32_t>();
        m.pose = r.GetPose();
        m.stage = r.Get<std::uint8_t>();
        m.range_m = r.Get<float>();
        sink.OnBroadcast(robot, m);
        break;
      }
      case RecordType::kStage: {
        StageEvent e;
        e.stamp_s = stamp;
        e.stage = static_cast<CreepStage>(r.Get<std::uint8_t>());
        sink.OnStage(e);
        break;
      }
      default:
        r.Fail("unknown record type " + std::to_string(static_cast<int>(type)));
    }
    if (r.Pos() != end) r.Fail("record payload size mismatch");
    ++summary.records;
  }
}

}  // namespace

ReplaySummary ReplayRecording(const std::filesystem::path& path, MeasurementSink& sink,
                              const std::function<void(RobotId, const StampedPose&)>& truth) {
  RecordingFile f(path);
  ReplaySummary summary;
  std::uint32_t version = 0;
  summary.metadata_json = Header(f, &version);
  if (version == 1) {
    // No blocks, no checksums: the records follow the header to the end.
    const std::uint64_t at = f.Pos();
    const std::string rest = f.Bytes(f.Left(), "records");
    ParseRecords(rest.data(), rest.size(), at, f.Name(), sink, truth, summary);
    return summary;
  }
  // Versions 2 to 5: blocks of whole records, each with its length and CRC-32, read one at a
  // time; from version 3 on they are packed (recording_blocks.h).
  std::string block;
  while (f.Left() > 0) {
    const std::uint64_t at = f.Pos();
    const auto bytes = f.Get<std::uint32_t>("block length");
    const auto crc = f.Get<std::uint32_t>("block checksum");
    if (bytes > f.Left()) f.Fail("block of " + std::to_string(bytes) + " bytes runs past the end of the file (truncated)", at);
    block.resize(bytes);
    f.Read(block.data(), bytes, "block");
    if (Crc32(block.data(), block.size()) != crc) f.Fail("block checksum mismatch (the file is damaged)", at);
    if (version >= 3) {
      // Offsets in messages are then the block's own (its records unpacked).
      const std::string records =
          UnpackRecordBlock(block.data(), block.size(),
                            f.Name() + ": block at byte " + std::to_string(at) + ": ", version);
      ParseRecords(records.data(), records.size(), 0,
                   f.Name() + " (block at byte " + std::to_string(at) + ")", sink, truth, summary);
    } else {
      ParseRecords(block.data(), block.size(), at + 8, f.Name(), sink, truth, summary);
    }
  }
  return summary;
}

}  // namespace pipeslam
