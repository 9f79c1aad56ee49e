#include "io/recording.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>

#include "io/recording_blocks.h"

namespace pipeslam {
namespace {

// Collects everything a replay hands over.
struct Collect final : MeasurementSink {
  std::vector<ImuSample> imu;
  std::vector<WheelTicks> ticks;
  std::vector<RangeReading> ranges;
  std::vector<GpsFix> gps;
  std::vector<LidarScan> scans;
  std::vector<BroadcastMessage> broadcasts;
  std::vector<StageEvent> stages;
  void OnImu(RobotId, const ImuSample& s) override { imu.push_back(s); }
  void OnWheelTicks(RobotId, const WheelTicks& t) override { ticks.push_back(t); }
  void OnRange(const RangeReading& r) override { ranges.push_back(r); }
  void OnGps(RobotId, const GpsFix& f) override { gps.push_back(f); }
  void OnLidar(const LidarScan& s) override { scans.push_back(s); }
  void OnBroadcast(RobotId, const BroadcastMessage& m) override { broadcasts.push_back(m); }
  void OnStage(const StageEvent& e) override { stages.push_back(e); }
};

std::filesystem::path Temp(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("pipeslam_rec_" + name);
}

void WriteSample(const std::filesystem::path& path) {
  RecordingWriter w(path, "{\"hello\": 1}");
  ImuSample s;
  s.stamp_s = 0.005;
  s.gyro_rad_s = {0.1f, 0.2f, 0.3f};
  s.accel_m_s2 = {0.0f, 0.0f, 9.81f};
  w.OnImu(RobotId::kFollower, s);
  w.OnWheelTicks(RobotId::kLeader, WheelTicks{0.02, 123, -45});
  w.OnRange(RangeReading{0.1, 1.234f, 0.5f});
  GpsFix f;
  f.stamp_s = 1.0;
  f.world_p_antenna = {1, 2, 3};
  w.OnGps(RobotId::kLeader, f);
  LidarScan scan;
  scan.stamp_s = 2.0;
  scan.channels = 2;
  scan.columns = 3;
  scan.column_period_s = 0.01;
  scan.range_2mm = {1, 2, 3, 4, 5, 6};
  w.OnLidar(scan);
  BroadcastMessage m;
  m.sent_s = 2.5;
  m.received_s = 2.52;
  m.kind = 1;
  m.sequence = 7;
  m.pose.world_p_body = {4, 5, 6};
  w.OnBroadcast(RobotId::kFollower, m);
  w.OnStage(StageEvent{3.0, CreepStage::kContract});
  w.OnTruth(RobotId::kLeader, StampedPose{3.0, {}});
  w.Close();
}

TEST(Recording, RoundTripsEveryRecordType) {
  const auto path = Temp("ok.psrec");
  WriteSample(path);
  EXPECT_EQ(ReadRecordingMetadata(path), "{\"hello\": 1}");
  Collect c;
  int truths = 0;
  const ReplaySummary s = ReplayRecording(path, c, [&](RobotId, const StampedPose&) { ++truths; });
  EXPECT_EQ(s.records, 8);
  ASSERT_EQ(c.imu.size(), 1u);
  EXPECT_EQ(c.imu[0].gyro_rad_s.y(), 0.2f);
  ASSERT_EQ(c.ticks.size(), 1u);
  EXPECT_EQ(c.ticks[0].right_ticks, -45);
  EXPECT_EQ(c.ranges.at(0).range_m, 1.234f);
  EXPECT_EQ(c.gps.at(0).world_p_antenna.z(), 3.0);
  EXPECT_EQ(c.scans.at(0).range_2mm, (std::vector<std::uint16_t>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(c.broadcasts.at(0).sequence, 7u);
  EXPECT_EQ(c.broadcasts.at(0).pose.world_p_body.y(), 5.0);
  EXPECT_EQ(c.stages.at(0).stage, CreepStage::kContract);
  EXPECT_EQ(truths, 1);
  std::filesystem::remove(path);
}

// An IMU that outputs 16-bit counts is recorded as those counts (type 9) and read back as the
// very floats it gave; a sample whose values are not counts of its resolution is recorded as
// floats (type 2), so nothing is rounded on the way.
TEST(Recording, ImuCountsComeBackAsTheSameFloats) {
  const auto path = Temp("counts.psrec");
  const float gyro_lsb = 6.9813170e-4f, accel_lsb = 8.1722083e-3f;
  std::vector<ImuSample> written;
  for (int k = 0; k < 300; ++k) {
    ImuSample s;
    s.stamp_s = 0.005 * k;
    for (int i = 0; i < 3; ++i) {
      s.gyro_rad_s[i] = ImuCountValue(ImuCount(0.01 * (k - 150) + 0.3 * i, gyro_lsb), gyro_lsb);
      s.accel_m_s2[i] = ImuCountValue(ImuCount(9.81 * i - 0.07 * k, accel_lsb), accel_lsb);
    }
    s.gyro_lsb_rad_s = gyro_lsb;
    s.accel_lsb_m_s2 = accel_lsb;
    written.push_back(s);
  }
  written[7].gyro_rad_s.y() += 1e-5f;  // not a count any more
  {
    RecordingWriter w(path, "{}");
    for (const ImuSample& s : written) w.OnImu(RobotId::kLeader, s);
    w.Close();
  }
  Collect c;
  ReplayRecording(path, c);
  ASSERT_EQ(c.imu.size(), written.size());
  for (std::size_t k = 0; k < written.size(); ++k) {
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(c.imu[k].gyro_rad_s[i], written[k].gyro_rad_s[i]) << k;
      EXPECT_EQ(c.imu[k].accel_m_s2[i], written[k].accel_m_s2[i]) << k;
    }
    EXPECT_EQ(c.imu[k].stamp_s, written[k].stamp_s);
  }
  EXPECT_EQ(c.imu[0].gyro_lsb_rad_s, gyro_lsb);
  EXPECT_EQ(c.imu[7].gyro_lsb_rad_s, 0.0f);  // came back as floats
  // The raw records: 14 bytes of header and 20 of counts, against 24 of floats.
  {
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::size_t block = 8 + 4 + 4 + 2 + 4;  // magic, version, metadata "{}", its CRC
    std::uint32_t stored = 0;
    std::memcpy(&stored, bytes.data() + block, 4);
    const std::string records =
        UnpackRecordBlock(bytes.data() + block + 8, stored, "test: ", kRecordingVersion);
    EXPECT_EQ(records.size(), 299 * (14 + 20) + (14 + 24));
    EXPECT_EQ(records[0], static_cast<char>(RecordType::kImuCounts));
  }
  std::filesystem::remove(path);
}

TEST(Recording, DamagedFilesAreRefusedWithPosition) {
  const auto path = Temp("damaged.psrec");
  WriteSample(path);
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size - 3);
  Collect c;
  try {
    ReplayRecording(path, c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated) at byte"), std::string::npos) << e.what();
  }
  {
    std::ofstream out(path, std::ios::binary);
    out << "not a recording at all";
  }
  EXPECT_THROW(ReplayRecording(path, c), std::runtime_error);
  std::filesystem::remove(path);
  EXPECT_THROW(ReplayRecording(Temp("none.psrec"), c), std::runtime_error);
}

// A metadata length near 2^32 (16 + n wrapped around in 32 bits and allocated a few bytes, then
// read past them) is refused by the file's real size before anything is allocated.
TEST(Recording, AHugeDeclaredMetadataLengthIsRefused) {
  const auto path = Temp("huge.psrec");
  WriteSample(path);
  {
    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(12);
    const std::uint32_t n = 0xFFFFFFF1u;
    f.write(reinterpret_cast<const char*>(&n), 4);
  }
  for (int which = 0; which < 2; ++which) {
    try {
      Collect c;
      if (which == 0) ReadRecordingMetadata(path);
      else ReplayRecording(path, c);
      FAIL() << "accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("metadata of 4294967281 bytes runs past the end"), std::string::npos) << e.what();
    }
  }
  std::filesystem::remove(path);
}

// Every single-byte change after the magic and version is reported: by the metadata's or a
// block's checksum, or by a length check. None replays as if nothing were wrong.
TEST(Recording, EveryFlippedByteIsReported) {
  const auto path = Temp("flip.psrec");
  WriteSample(path);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  int refused = 0;
  for (std::size_t i = 12; i < bytes.size(); ++i) {
    std::string damaged = bytes;
    damaged[i] = static_cast<char>(damaged[i] ^ 0x5a);
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out.write(damaged.data(), static_cast<std::streamsize>(damaged.size()));
    }
    Collect c;
    try {
      ReplayRecording(path, c);
      ADD_FAILURE() << "byte " << i << " flipped and the recording replayed";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
      ++refused;
    }
  }
  EXPECT_EQ(refused, static_cast<int>(bytes.size() - 12));
  std::filesystem::remove(path);
}

// A block of every kind of record, some of them many times (IMU at 200 Hz, sweeps of noisy
// ranges, stamps that are not round), packed and unpacked: the very same bytes, and far fewer.
TEST(RecordingBlocks, PackAndUnpackGiveTheSameBytes) {
  std::mt19937 rng(4);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::string records;
  const auto record = [&](std::uint8_t type, std::uint8_t robot, double stamp,
                          const std::string& payload) {
    records.push_back(static_cast<char>(type));
    records.push_back(static_cast<char>(robot));
    const auto n = static_cast<std::uint32_t>(payload.size());
    records.append(reinterpret_cast<const char*>(&n), 4);
    records.append(reinterpret_cast<const char*>(&stamp), 8);
    records += payload;
  };
  for (int i = 0; i < 4000; ++i) {
    const double t = 0.005 * i + 1e-7 * (i % 3);
    float imu[6] = {noise(rng), noise(rng), 0.02f + noise(rng),
                    noise(rng), noise(rng), 9.81f + noise(rng)};
    record(2, static_cast<std::uint8_t>(i % 2), t,
           std::string(reinterpret_cast<const char*>(imu), sizeof(imu)));
    if (i % 4 == 0) {
      const std::int64_t ticks[2] = {i * 3, -i * 3 + 1};
      record(3, 0, t, std::string(reinterpret_cast<const char*>(ticks), sizeof(ticks)));
    }
    if (i % 20 == 0) {
      std::string scan(12, '\0');
      for (int c = 0; c < 900; ++c) {
        const auto r =
            static_cast<std::uint16_t>(250 + 40 * std::sin(0.007 * c) + noise(rng) * 100);
        scan.append(reinterpret_cast<const char*>(&r), 2);
      }
      record(6, 0, t, scan);
    }
    if (i % 1000 == 0) record(8, 0, t, std::string(1, static_cast<char>(i / 1000)));
  }
  record(4, 1, 99.0, std::string(8, 'x'));  // a group of one, last
  for (const std::uint32_t version : {3u, 4u, 5u}) {
    const std::string packed = PackRecordBlock(records, version);
    EXPECT_EQ(UnpackRecordBlock(packed.data(), packed.size(), "", version), records) << version;
    EXPECT_LT(packed.size(), records.size() / 2) << records.size() << " bytes";
    const std::string empty = PackRecordBlock("", version);
    EXPECT_EQ(UnpackRecordBlock(empty.data(), empty.size(), "", version), "");
  }
}

// Sweeps of a pipe wall with the VLP-16's 3 cm noise (15 units of 2 mm): version 5's zigzagged
// row differences come back as the same bytes and pack smaller than version 4's two's
// complement ones (whose every step down has a high byte of 0xff); a version-4 block read as
// version 5 does not give the records back.
TEST(RecordingBlocks, ZigzaggedSweepsPackSmallerAndTheSame) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 15.0);
  std::string records;
  for (int k = 0; k < 16; ++k) {
    std::string payload(12, '\0');
    for (int ch = 0; ch < 16; ++ch) {
      for (int c = 0; c < 1800; ++c) {
        const double wall = 250.0 / std::cos(0.02 * (ch - 7.5)) + 10.0 * std::sin(0.0035 * c);
        const auto r = static_cast<std::uint16_t>(std::lround(wall + noise(rng)));
        payload.append(reinterpret_cast<const char*>(&r), 2);
      }
    }
    records.push_back(static_cast<char>(RecordType::kLidar));
    records.push_back('\0');
    const auto n = static_cast<std::uint32_t>(payload.size());
    records.append(reinterpret_cast<const char*>(&n), 4);
    const double stamp = 0.5 * k;
    records.append(reinterpret_cast<const char*>(&stamp), 8);
    records += payload;
  }
  const std::string v4 = PackRecordBlock(records, 4), v5 = PackRecordBlock(records, 5);
  EXPECT_EQ(UnpackRecordBlock(v4.data(), v4.size(), "", 4), records);
  EXPECT_EQ(UnpackRecordBlock(v5.data(), v5.size(), "", 5), records);
  EXPECT_LT(v5.size(), 0.9 * v4.size()) << v4.size() << " bytes as version 4";
  EXPECT_NE(UnpackRecordBlock(v4.data(), v4.size(), "", 5), records);
}

// A block whose checksum was made to fit but whose contents are not a packed block.
TEST(RecordingBlocks, ABlockThatDoesNotUnpackIsRefusedByName) {
  const auto reason = [](const std::string& stored) {
    try {
      UnpackRecordBlock(stored.data(), stored.size(),
                        "r.psrec: block at byte 40: ", kRecordingVersion);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(reason("garbage that is not zstd"),
            "r.psrec: block at byte 40: damaged block (not a zstd frame with its size)");
  std::string packed =
      PackRecordBlock(std::string("\x02\x00\x04\x00\x00\x00", 6) + std::string(8, '\0') + "abcd",
                      kRecordingVersion);
  EXPECT_EQ(reason(packed.substr(0, packed.size() - 2))
                .rfind("r.psrec: block at byte 40: damaged block (zstd", 0),
            0u);
}

// A recording of an older version written byte by byte: its header (metadata "{}") and one
// block of the given bytes, with their checksums.
std::filesystem::path WriteOneBlockRecording(const std::string& name, std::uint32_t version,
                                             const std::string& block) {
  const std::string meta = "{}";
  std::string file = "PSLMREC\n";
  const auto put = [&](std::uint32_t v) { file.append(reinterpret_cast<const char*>(&v), 4); };
  put(version);
  put(static_cast<std::uint32_t>(meta.size()));
  file += meta;
  put(Crc32(meta.data(), meta.size()));
  put(static_cast<std::uint32_t>(block.size()));
  put(Crc32(block.data(), block.size()));
  file += block;
  const auto path = Temp(name);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(file.data(), static_cast<std::streamsize>(file.size()));
  return path;
}

// A version-2 recording (blocks as they are), written here byte by byte, still replays.
TEST(Recording, VersionTwoIsStillRead) {
  std::string records;
  const double stamp = 0.25;
  const std::int64_t ticks[2] = {10, 12};
  records += std::string("\x03\x00", 2);
  const std::uint32_t n = sizeof(ticks);
  records.append(reinterpret_cast<const char*>(&n), 4);
  records.append(reinterpret_cast<const char*>(&stamp), 8);
  records.append(reinterpret_cast<const char*>(ticks), sizeof(ticks));
  const auto path = WriteOneBlockRecording("v2.psrec", 2, records);
  Collect c;
  EXPECT_EQ(ReplayRecording(path, c).records, 1);
  ASSERT_EQ(c.ticks.size(), 1u);
  EXPECT_EQ(c.ticks[0].right_ticks, 12);
  std::filesystem::remove(path);
}

// A version-4 recording (its LiDAR rows' differences as two's complement), written here with
// version 4's packing, still replays to the very sweep.
TEST(Recording, VersionFourIsStillRead) {
  std::string records;
  const double stamp = 1.5, period = 5.5e-5;
  const std::uint16_t channels = 2, columns = 3;
  const std::uint16_t ranges[6] = {500, 498, 503, 0, 501, 65535};
  records += std::string("\x06\x00", 2);
  const std::uint32_t n = sizeof(period) + 4 + sizeof(ranges);
  records.append(reinterpret_cast<const char*>(&n), 4);
  records.append(reinterpret_cast<const char*>(&stamp), 8);
  records.append(reinterpret_cast<const char*>(&period), 8);
  records.append(reinterpret_cast<const char*>(&channels), 2);
  records.append(reinterpret_cast<const char*>(&columns), 2);
  records.append(reinterpret_cast<const char*>(ranges), sizeof(ranges));
  const auto path = WriteOneBlockRecording("v4.psrec", 4, PackRecordBlock(records, 4));
  Collect c;
  EXPECT_EQ(ReplayRecording(path, c).records, 1);
  ASSERT_EQ(c.scans.size(), 1u);
  EXPECT_EQ(c.scans[0].range_2mm, std::vector<std::uint16_t>(ranges, ranges + 6));
  EXPECT_EQ(c.scans[0].column_period_s, period);
  std::filesystem::remove(path);
}

TEST(Recording, UnclosedWriterLeavesNoFile) {
  const auto path = Temp("unclosed.psrec");
  std::filesystem::remove(path);
  {
    RecordingWriter w(path, "{}");
    w.OnStage(StageEvent{});
  }
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
}  // namespace pipeslam
