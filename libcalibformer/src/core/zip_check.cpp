#include "calibformer/core/zip_check.h"

#include <algorithm>
#include <cstring>
#include <fstream>

#include <zlib.h>

#include "calibformer/core/error.h"

namespace calibformer::core {
namespace fs = std::filesystem;
namespace {
constexpr std::uint32_t kEndSignature = 0x06054b50;       // end of central directory
constexpr std::uint32_t kZip64EndSignature = 0x06064b50;  // zip64 end of central directory
constexpr std::uint32_t kZip64LocatorSignature = 0x07064b50;
constexpr std::uint32_t kCentralSignature = 0x02014b50;
constexpr std::uint32_t kLocalSignature = 0x04034b50;
constexpr std::size_t kEndBytes = 22, kZip64EndBytes = 56, kZip64LocatorBytes = 20;
constexpr std::size_t kCentralBytes = 46, kLocalBytes = 30;
constexpr std::size_t kMaxComment = 65535;

std::uint64_t le(const unsigned char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

class Reader {
 public:
  explicit Reader(const fs::path& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw IoError("cannot open checkpoint '" + path.string() + "'");
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
  }
  std::uint64_t size() const { return size_; }
  std::vector<unsigned char> read(std::uint64_t offset, std::uint64_t n) {
    if (offset > size_ || n > size_ - offset) fail("a read past the end of the file");
    std::vector<unsigned char> out(static_cast<std::size_t>(n));
    in_.seekg(static_cast<std::streamoff>(offset));
    in_.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(n));
    if (!in_) throw IoError(path_.string() + ": short read");
    return out;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw FormatError(path_.string() + ": not a valid checkpoint archive (" + what + ")");
  }

 private:
  fs::path path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

constexpr std::uint64_t kChunkBytes = std::uint64_t{1} << 20;

/// CRC-32 of `n` stored bytes at `offset`, read 1 MiB at a time.
std::uint64_t stored_crc(Reader& r, std::uint64_t offset, std::uint64_t n) {
  uLong crc = crc32(0L, Z_NULL, 0);
  for (std::uint64_t done = 0; done < n;) {
    const std::uint64_t k = std::min(n - done, kChunkBytes);
    const auto chunk = r.read(offset + done, k);
    crc = crc32(crc, chunk.data(), static_cast<uInt>(chunk.size()));
    done += k;
  }
  return crc;
}

/// CRC-32 of a deflated entry's unpacked bytes, inflated 1 MiB at a time; the stream must end
/// exactly at the size the directory declares (which bounds the work: a deflate bomb stops at
/// the declared size).
std::uint64_t deflated_crc(Reader& r, const ZipEntry& e, const std::string& name) {
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) r.fail("zlib could not start inflating");
  struct End {
    z_stream* z;
    ~End() { inflateEnd(z); }
  } end{&z};
  std::vector<unsigned char> out(static_cast<std::size_t>(kChunkBytes));
  uLong crc = crc32(0L, Z_NULL, 0);
  std::uint64_t read = 0, unpacked = 0;
  int status = Z_OK;
  std::vector<unsigned char> in;
  while (status != Z_STREAM_END) {
    if (z.avail_in == 0 && read < e.stored_size) {
      const std::uint64_t k = std::min(e.stored_size - read, kChunkBytes);
      in = r.read(e.data_offset + read, k);
      read += k;
      z.next_in = in.data();
      z.avail_in = static_cast<uInt>(in.size());
    }
    z.next_out = out.data();
    z.avail_out = static_cast<uInt>(out.size());
    status = inflate(&z, Z_NO_FLUSH);
    if (status == Z_BUF_ERROR) break;  // no progress: the stored bytes end mid-stream
    if (status != Z_OK && status != Z_STREAM_END) {
      r.fail("deflated entry '" + name + "' does not inflate (zlib status " +
             std::to_string(status) + ")");
    }
    const std::uint64_t produced = out.size() - z.avail_out;
    unpacked += produced;
    if (unpacked > e.size) {
      r.fail("deflated entry '" + name + "' unpacks to more than the " + std::to_string(e.size) +
             " bytes the directory says");
    }
    crc = crc32(crc, out.data(), static_cast<uInt>(produced));
  }
  if (status != Z_STREAM_END || unpacked != e.size) {
    r.fail("deflated entry '" + name + "' ends after " + std::to_string(unpacked) +
           " unpacked bytes, the directory says " + std::to_string(e.size));
  }
  return crc;
}

struct Directory {
  std::uint64_t entries = 0, size = 0, offset = 0;
};

/// The end record (plain or zip64) of the archive.
Directory find_directory(Reader& r) {
  if (r.size() < kEndBytes)
    r.fail("the file is " + std::to_string(r.size()) + " bytes, shorter than a ZIP end record");
  const std::uint64_t tail = std::min<std::uint64_t>(r.size(), kEndBytes + kMaxComment);
  const auto buf = r.read(r.size() - tail, tail);
  std::int64_t at = -1;
  for (std::int64_t i = static_cast<std::int64_t>(tail - kEndBytes); i >= 0; --i) {
    if (le(&buf[static_cast<std::size_t>(i)], 4) == kEndSignature) {
      at = i;
      break;
    }
  }
  if (at < 0) r.fail("no ZIP end-of-directory record");
  const unsigned char* e = &buf[static_cast<std::size_t>(at)];
  const std::uint64_t end_offset = r.size() - tail + static_cast<std::uint64_t>(at);
  if (le(e + 4, 2) != 0 || le(e + 6, 2) != 0) r.fail("a multi-disk archive");
  Directory d{le(e + 10, 2), le(e + 12, 4), le(e + 16, 4)};
  if (le(e + 8, 2) != d.entries) r.fail("entry counts disagree");
  const bool zip64 = d.entries == 0xFFFF || d.size == 0xFFFFFFFF || d.offset == 0xFFFFFFFF;
  std::uint64_t directory_end = end_offset;
  if (zip64) {
    if (end_offset < kZip64LocatorBytes) r.fail("no zip64 locator");
    const auto loc = r.read(end_offset - kZip64LocatorBytes, kZip64LocatorBytes);
    if (le(loc.data(), 4) != kZip64LocatorSignature) r.fail("no zip64 locator");
    const std::uint64_t rec_offset = le(&loc[8], 8);
    const auto rec = r.read(rec_offset, kZip64EndBytes);
    if (le(rec.data(), 4) != kZip64EndSignature) r.fail("a bad zip64 end record");
    d = {le(&rec[32], 8), le(&rec[40], 8), le(&rec[48], 8)};
    directory_end = rec_offset;
  }
  if (d.offset > directory_end || d.size > directory_end - d.offset) {
    r.fail("the central directory (offset " + std::to_string(d.offset) + ", " +
           std::to_string(d.size) + " bytes) lies past its end record at " +
           std::to_string(directory_end));
  }
  return d;
}

/// Sizes and offset from a zip64 extra field where the 32-bit fields hold 0xFFFFFFFF.
void apply_zip64_extra(const unsigned char* extra,
                       std::size_t n,
                       std::uint64_t* uncompressed,
                       std::uint64_t* compressed,
                       std::uint64_t* offset,
                       Reader& r) {
  std::size_t pos = 0;
  while (pos + 4 <= n) {
    const std::uint64_t id = le(extra + pos, 2), len = le(extra + pos + 2, 2);
    if (pos + 4 + len > n) r.fail("an extra field past its entry");
    if (id == 0x0001) {
      std::size_t q = pos + 4;
      for (std::uint64_t* field : {uncompressed, compressed, offset}) {
        if (*field != 0xFFFFFFFF) continue;
        if (q + 8 > pos + 4 + len) r.fail("a short zip64 extra field");
        *field = le(extra + q, 8);
        q += 8;
      }
      return;
    }
    pos += 4 + static_cast<std::size_t>(len);
  }
}
}  // namespace

namespace {
/// The directory's limits: entries and size. @throws through r.fail.
void check_directory_limits(const Directory& d, const ZipLimits& limits, Reader& r) {
  if (d.entries == 0) r.fail("an empty archive");
  if (d.entries > limits.max_entries) {
    r.fail(std::to_string(d.entries) + " entries, expected at most " +
           std::to_string(limits.max_entries));
  }
  if (d.size > limits.max_directory_bytes) {
    r.fail("a central directory of " + std::to_string(d.size) + " bytes, expected at most " +
           std::to_string(limits.max_directory_bytes));
  }
}

/// One central directory entry, as read from it.
struct CentralEntry {
  ZipEntry entry;  ///< its name; size and stored size from the directory
  std::uint64_t method = 0, local = 0, crc = 0;
  std::size_t name_len = 0, bytes = 0;  ///< the name's length; the record's length
};

/// Entry `i` of the directory at `pos`, with its zip64 sizes. @throws through r.fail.
CentralEntry read_central_entry(const std::vector<unsigned char>& dir,
                                std::size_t pos,
                                std::uint64_t i,
                                Reader& r) {
  if (pos + kCentralBytes > dir.size() || le(&dir[pos], 4) != kCentralSignature) {
    r.fail("directory entry " + std::to_string(i) + " is missing or truncated");
  }
  const unsigned char* c = &dir[pos];
  CentralEntry ce;
  ce.method = le(c + 10, 2);
  ce.crc = le(c + 16, 4);
  std::uint64_t compressed = le(c + 20, 4), uncompressed = le(c + 24, 4);
  ce.name_len = le(c + 28, 2);
  const std::size_t extra_len = le(c + 30, 2), comment_len = le(c + 32, 2);
  ce.local = le(c + 42, 4);
  ce.bytes = kCentralBytes + ce.name_len + extra_len + comment_len;
  if (pos + ce.bytes > dir.size()) {
    r.fail("directory entry " + std::to_string(i) + " runs past the directory");
  }
  ce.entry.name.assign(reinterpret_cast<const char*>(c + kCentralBytes), ce.name_len);
  apply_zip64_extra(c + kCentralBytes + ce.name_len, extra_len, &uncompressed, &compressed,
                    &ce.local, r);
  if (ce.entry.name.empty() || ce.entry.name.find('\0') != std::string::npos) {
    r.fail("directory entry " + std::to_string(i) + " has no valid name");
  }
  ce.entry.size = uncompressed;
  ce.entry.stored_size = compressed;
  return ce;
}

/// The entry's compression: stored or deflated, within the limits.
void check_method(const CentralEntry& ce, const ZipLimits& limits, Reader& r) {
  const ZipEntry& e = ce.entry;
  // LibTorch stores tensors and pickles, and deflates only the TorchScript code entries.
  if (ce.method == 0 && e.stored_size != e.size) {
    r.fail("stored entry '" + e.name + "' has " + std::to_string(e.stored_size) +
           " bytes in the file but " + std::to_string(e.size) + " unpacked");
  }
  if (ce.method != 0 && ce.method != 8) {
    r.fail("entry '" + e.name + "' uses compression method " + std::to_string(ce.method) +
           ", expected 0 (stored) or 8 (deflate)");
  }
  if (ce.method == 8 && e.size > limits.max_deflated_entry_bytes) {
    r.fail("deflated entry '" + e.name + "' unpacks to " + std::to_string(e.size) +
           " bytes, expected at most " + std::to_string(limits.max_deflated_entry_bytes));
  }
}

/// The local header must agree with the directory, and the data must end before the
/// directory; sets the entry's data offset.
void locate_data(CentralEntry& ce, const Directory& d, Reader& r) {
  ZipEntry& e = ce.entry;
  const auto lh = r.read(ce.local, kLocalBytes);
  if (le(lh.data(), 4) != kLocalSignature || le(&lh[26], 2) != ce.name_len) {
    r.fail("entry '" + e.name + "' has no matching local header at offset " +
           std::to_string(ce.local));
  }
  const auto local_name = r.read(ce.local + kLocalBytes, ce.name_len);
  if (std::memcmp(local_name.data(), e.name.data(), ce.name_len) != 0) {
    r.fail("entry '" + e.name + "': the local header names another entry");
  }
  e.data_offset = ce.local + kLocalBytes + ce.name_len + le(&lh[28], 2);
  if (e.data_offset > d.offset || e.stored_size > d.offset - e.data_offset) {
    r.fail("entry '" + e.name + "' (" + std::to_string(e.stored_size) + " bytes at offset " +
           std::to_string(e.data_offset) + ") runs past the data area");
  }
}

/// LibTorch 1.13 never checks the CRC-32; a damaged entry would reach its unpickler or its
/// TorchScript parser (whose crashes on damaged input are upstream issues,
/// docs/reliability.md).
void check_crc(const CentralEntry& ce, Reader& r) {
  const ZipEntry& e = ce.entry;
  const std::uint64_t crc =
      ce.method == 0 ? stored_crc(r, e.data_offset, e.size) : deflated_crc(r, e, e.name);
  if (crc != ce.crc) {
    r.fail("entry '" + e.name + "' is damaged (CRC-32 " + std::to_string(crc) +
           ", the directory says " + std::to_string(ce.crc) + ")");
  }
}
}  // namespace

std::vector<ZipEntry> check_zip_archive(const fs::path& path, const ZipLimits& limits) {
  Reader r(path);
  if (r.size() > limits.max_file_bytes) {
    r.fail("the file is " + std::to_string(r.size()) + " bytes, expected at most " +
           std::to_string(limits.max_file_bytes));
  }
  const Directory d = find_directory(r);
  check_directory_limits(d, limits, r);
  const auto dir = r.read(d.offset, d.size);
  std::vector<ZipEntry> entries;
  std::size_t pos = 0;
  for (std::uint64_t i = 0; i < d.entries; ++i) {
    CentralEntry ce = read_central_entry(dir, pos, i, r);
    check_method(ce, limits, r);
    locate_data(ce, d, r);
    check_crc(ce, r);
    entries.push_back(std::move(ce.entry));
    pos += ce.bytes;
  }
  return entries;
}

}  // namespace calibformer::core
