// How versions 3 to 5 of the recording format store a block of records (engine/io/RECORDING.md):
// the records' fields regrouped so that alike bytes sit together, then zstd. Lossless: Unpack gives
// back the very bytes Pack was given, so a replay is bit for bit the live run's.
//   - the record headers as planes: every type, every robot, each byte of the payload sizes,
//     each byte of the stamps XOR the previous stamp's bits (successive stamps share most);
//   - the payloads grouped by (type, size) in order of first appearance; a group of records up
//     to 256 bytes as byte planes (all records' first byte, then their second, ...); a LiDAR
//     sweep as 16-bit differences along its rows, low bytes then high bytes. From version 5 on
//     each difference is zigzagged (0, -1, 1, -2, ... as 0, 1, 2, 3, ...): a small step of
//     either sign then has a zero high byte, where as two's complement a step down has 0xff.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace pipeslam {

// The largest block Unpack accepts (the writer closes one at about 1 MiB).
constexpr std::size_t kMaxRecordingBlockBytes = 64u << 20;

// `records` must be whole records (u8 type, u8 robot, u32 payload bytes, f64 stamp, payload).
// `version` is the recording's (3 to 5; the writer's is kRecordingVersion, io/recording.h).
std::string PackRecordBlock(const std::string& records, std::uint32_t version);
// Throws std::runtime_error(where + "...") for a block that does not unpack.
std::string UnpackRecordBlock(const char* stored, std::size_t size, const std::string& where,
                              std::uint32_t version);

}  // namespace pipeslam
