#include "io/recording_blocks.h"

#include <zstd.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

namespace pipeslam {
namespace {

constexpr std::size_t kHeaderBytes = 14;  // u8 type, u8 robot, u32 payload, f64 stamp
constexpr std::uint8_t kLidarType = 6;
constexpr std::uint32_t kPlanesUpTo = 256;
constexpr int kZstdLevel = 1;
constexpr std::uint32_t kZigzagFrom = 5;  // the version whose LiDAR differences are zigzagged

std::uint16_t Zigzag(std::uint16_t d) {
  const auto s = static_cast<std::int16_t>(d);
  return static_cast<std::uint16_t>((static_cast<std::uint16_t>(s) << 1) ^
                                    static_cast<std::uint16_t>(s >> 15));
}
std::uint16_t Unzigzag(std::uint16_t z) {
  return static_cast<std::uint16_t>((z >> 1) ^ static_cast<std::uint16_t>(-(z & 1)));
}

struct Record {
  std::uint8_t type = 0, robot = 0;
  std::uint32_t payload = 0;
  std::uint64_t stamp_bits = 0;
  std::size_t payload_at = 0;  // in the unpacked block
};

// The records of one (type, payload size), in block order.
struct Group {
  std::uint8_t type = 0;
  std::uint32_t size = 0;
  std::vector<std::size_t> members;  // indices into the block's records
};

// The groups in order of first appearance.
std::vector<Group> Groups(const std::vector<Record>& records) {
  std::map<std::pair<std::uint8_t, std::uint32_t>, std::size_t> index;
  std::vector<Group> groups;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto [it, added] =
        index.emplace(std::pair{records[i].type, records[i].payload}, groups.size());
    if (added) groups.push_back({records[i].type, records[i].payload, {}});
    groups[it->second].members.push_back(i);
  }
  return groups;
}

template <typename T>
void PutPlanes(std::string& out, const std::vector<T>& values) {
  for (std::size_t b = 0; b < sizeof(T); ++b) {
    for (const T& v : values) out.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
  }
}

class Cursor {
 public:
  Cursor(const std::string& data, const std::string& where) : data_(data), where_(where) {}
  const char* Take(std::size_t n) {
    if (n > data_.size() - pos_) Fail("its fields run past its end");
    const char* at = data_.data() + pos_;
    pos_ += n;
    return at;
  }
  template <typename T>
  std::vector<T> Planes(std::size_t count) {
    std::vector<T> values(count, 0);
    for (std::size_t b = 0; b < sizeof(T); ++b) {
      const auto* p = reinterpret_cast<const unsigned char*>(Take(count));
      for (std::size_t i = 0; i < count; ++i) values[i] |= static_cast<T>(p[i]) << (8 * b);
    }
    return values;
  }
  std::size_t Left() const { return data_.size() - pos_; }
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error(where_ + "damaged block (" + what + ")");
  }

 private:
  const std::string& data_;
  const std::string& where_;
  std::size_t pos_ = 0;
};

}  // namespace

std::string PackRecordBlock(const std::string& records, std::uint32_t version) {
  const bool zigzag = version >= kZigzagFrom;
  std::vector<Record> list;
  for (std::size_t at = 0; at < records.size();) {
    if (records.size() - at < kHeaderBytes) {
      throw std::logic_error("PackRecordBlock: a partial record header ends the block");
    }
    Record r;
    r.type = static_cast<std::uint8_t>(records[at]);
    r.robot = static_cast<std::uint8_t>(records[at + 1]);
    std::memcpy(&r.payload, records.data() + at + 2, 4);
    std::memcpy(&r.stamp_bits, records.data() + at + 6, 8);
    r.payload_at = at + kHeaderBytes;
    if (r.payload > records.size() - r.payload_at)
      throw std::logic_error("PackRecordBlock: a record runs past the block");
    list.push_back(r);
    at = r.payload_at + r.payload;
  }
  std::string out;
  const auto count = static_cast<std::uint32_t>(list.size());
  out.append(reinterpret_cast<const char*>(&count), 4);
  std::vector<std::uint8_t> types, robots;
  std::vector<std::uint32_t> sizes;
  std::vector<std::uint64_t> stamps;
  std::uint64_t previous = 0;
  for (const Record& r : list) {
    types.push_back(r.type);
    robots.push_back(r.robot);
    sizes.push_back(r.payload);
    stamps.push_back(r.stamp_bits ^ previous);
    previous = r.stamp_bits;
  }
  PutPlanes(out, types);
  PutPlanes(out, robots);
  PutPlanes(out, sizes);
  PutPlanes(out, stamps);
  for (const Group& group : Groups(list)) {
    const std::uint8_t type = group.type;
    const std::uint32_t size = group.size;
    std::vector<const char*> members;
    for (const std::size_t i : group.members)
      members.push_back(records.data() + list[i].payload_at);
    if (size <= kPlanesUpTo) {
      for (std::uint32_t b = 0; b < size; ++b) {
        for (const char* m : members) out.push_back(m[b]);
      }
    } else if (type == kLidarType && size % 2 == 0) {
      for (const char* m : members) {
        std::string high;
        std::uint16_t before = 0;
        for (std::uint32_t w = 0; w < size / 2; ++w) {
          std::uint16_t v;
          std::memcpy(&v, m + 2 * w, 2);
          auto d = static_cast<std::uint16_t>(v - before);
          if (zigzag) d = Zigzag(d);
          before = v;
          out.push_back(static_cast<char>(d & 0xff));
          high.push_back(static_cast<char>(d >> 8));
        }
        out += high;
      }
    } else {
      for (const char* m : members) out.append(m, size);
    }
  }
  std::string stored(ZSTD_compressBound(out.size()), '\0');
  const std::size_t n =
      ZSTD_compress(stored.data(), stored.size(), out.data(), out.size(), kZstdLevel);
  if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
  stored.resize(n);
  return stored;
}

std::string UnpackRecordBlock(const char* stored, std::size_t size, const std::string& where,
                              std::uint32_t version) {
  const bool zigzag = version >= kZigzagFrom;
  const unsigned long long declared = ZSTD_getFrameContentSize(stored, size);
  if (declared == ZSTD_CONTENTSIZE_ERROR || declared == ZSTD_CONTENTSIZE_UNKNOWN) {
    throw std::runtime_error(where + "damaged block (not a zstd frame with its size)");
  }
  if (declared > kMaxRecordingBlockBytes) {
    throw std::runtime_error(where + "damaged block (it declares " + std::to_string(declared) +
                             " bytes, more than a block holds)");
  }
  std::string packed(static_cast<std::size_t>(declared), '\0');
  const std::size_t n = ZSTD_decompress(packed.data(), packed.size(), stored, size);
  if (ZSTD_isError(n) || n != packed.size()) {
    throw std::runtime_error(where + "damaged block (zstd: " +
                             (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "short frame") + ")");
  }
  Cursor c(packed, where);
  std::uint32_t count = 0;
  std::memcpy(&count, c.Take(4), 4);
  if (count > c.Left() / kHeaderBytes) c.Fail("more records than its bytes can hold");
  const auto types = c.Planes<std::uint8_t>(count);
  const auto robots = c.Planes<std::uint8_t>(count);
  const auto sizes = c.Planes<std::uint32_t>(count);
  const auto stamps = c.Planes<std::uint64_t>(count);
  std::vector<Record> list(count);
  std::uint64_t previous = 0, total = 0;
  for (std::size_t i = 0; i < count; ++i) {
    list[i].type = types[i];
    list[i].robot = robots[i];
    list[i].payload = sizes[i];
    list[i].stamp_bits = stamps[i] ^ previous;
    previous = list[i].stamp_bits;
    total += kHeaderBytes + sizes[i];
  }
  if (total > kMaxRecordingBlockBytes || total - count * kHeaderBytes > c.Left()) {
    c.Fail("its records' sizes exceed its bytes");
  }
  std::string records(static_cast<std::size_t>(total), '\0');
  std::size_t at = 0;
  for (Record& r : list) {
    records[at] = static_cast<char>(r.type);
    records[at + 1] = static_cast<char>(r.robot);
    std::memcpy(&records[at + 2], &r.payload, 4);
    std::memcpy(&records[at + 6], &r.stamp_bits, 8);
    r.payload_at = at + kHeaderBytes;
    at = r.payload_at + r.payload;
  }
  for (const Group& group : Groups(list)) {
    const std::uint8_t type = group.type;
    const std::uint32_t size = group.size;
    std::vector<char*> members;
    for (const std::size_t i : group.members) members.push_back(&records[list[i].payload_at]);
    if (size <= kPlanesUpTo) {
      for (std::uint32_t b = 0; b < size; ++b) {
        const char* plane = c.Take(members.size());
        for (std::size_t k = 0; k < members.size(); ++k) members[k][b] = plane[k];
      }
    } else if (type == kLidarType && size % 2 == 0) {
      for (char* m : members) {
        const auto* low = reinterpret_cast<const unsigned char*>(c.Take(size / 2));
        const auto* high = reinterpret_cast<const unsigned char*>(c.Take(size / 2));
        std::uint16_t before = 0;
        for (std::uint32_t w = 0; w < size / 2; ++w) {
          auto d = static_cast<std::uint16_t>(low[w] | (high[w] << 8));
          if (zigzag) d = Unzigzag(d);
          const auto v = static_cast<std::uint16_t>(before + d);
          before = v;
          std::memcpy(m + 2 * w, &v, 2);
        }
      }
    } else {
      for (char* m : members) std::memcpy(m, c.Take(size), size);
    }
  }
  if (c.Left() != 0) c.Fail("bytes left over after its records");
  return records;
}

}  // namespace pipeslam
