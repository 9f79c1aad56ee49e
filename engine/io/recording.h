// The recording format: every measurement the engine saw, and the ground truth, in delivery
// order, so a mission can be replayed into the engine without the simulator. Documented in
// engine/io/RECORDING.md. Little-endian binary:
//   header  "PSLMREC\n" (8 bytes), u32 version (= 5), u32 n, n bytes of JSON metadata,
//           u32 CRC-32 of the metadata
//   block   u32 bytes, u32 CRC-32 of the bytes, then that many bytes: whole records, packed
//           (io/recording_blocks.h: regrouped alike bytes, then zstd)
//   record  u8 type, u8 robot, u32 payload bytes, f64 stamp_s, payload
// Version 5 zigzags the LiDAR rows' differences (io/recording_blocks.h); version 4 adds IMU
// samples as the device's 16-bit counts (type 9); versions 4 and 3 are read as well,
// version 2 (the blocks' records as they are) and version 1 (no checksums, the records straight
// after the metadata) are still read.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "core/atomic_file.h"
#include "core/measurement_sink.h"

namespace pipeslam {

constexpr std::uint32_t kRecordingVersion = 5;

// CRC-32 (IEEE 802.3, zlib's) of a byte range.
std::uint32_t Crc32(const char* data, std::size_t size);

enum class RecordType : std::uint8_t {
  kTruth = 1,
  kImu = 2,
  kWheelTicks = 3,
  kRange = 4,
  kGps = 5,
  kLidar = 6,
  kBroadcast = 7,
  kStage = 8,
  kImuCounts = 9
};

// Writes to "<path>.tmp.<pid>" and moves into place on Close(); an unclosed recording is
// removed, so a crashed run never leaves a truncated file under the final name.
class RecordingWriter final : public MeasurementSink {
 public:
  RecordingWriter(const std::filesystem::path& path, const std::string& metadata_json);
  void OnTruth(RobotId robot, const StampedPose& pose);
  void OnImu(RobotId robot, const ImuSample& sample) override;
  void OnWheelTicks(RobotId robot, const WheelTicks& ticks) override;
  void OnRange(const RangeReading& reading) override;
  void OnGps(RobotId robot, const GpsFix& fix) override;
  void OnLidar(const LidarScan& scan) override;
  void OnBroadcast(RobotId to, const BroadcastMessage& message) override;
  void OnStage(const StageEvent& event) override;
  void Close();
  std::uint64_t Bytes() const { return file_.BytesWritten(); }
  long Records() const { return records_; }

 private:
  void Begin(RecordType type, RobotId robot, std::uint32_t payload, double stamp);
  void Flush();
  void WriteBlock();
  AtomicFileWriter file_;
  std::string buffer_;
  long records_ = 0;
};

struct ReplaySummary {
  std::string metadata_json;
  long records = 0;
};

// Reads a recording and hands every record to the sink (and truth to the callback), in the
// order written. Throws std::runtime_error("<path>: <problem> at byte N") on a damaged file.
ReplaySummary ReplayRecording(const std::filesystem::path& path, MeasurementSink& sink,
                              const std::function<void(RobotId, const StampedPose&)>& truth = {});
// Only the metadata header.
std::string ReadRecordingMetadata(const std::filesystem::path& path);

}  // namespace pipeslam
