// Hostile sizes (docs/reliability.md): inputs that claim far more than they hold, or that would
// make a reader take unbounded memory or time, fail fast with a message and bounded memory.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <tuple>

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/zip_check.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/kitti_sequence.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/io/velodyne_io.h"

#include "io/thrown_message.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testutil::thrown_message;

/// Peak memory may grow by at most this much while a hostile input is refused [MiB].
constexpr double kMaxGrowthMb = 16.0;

/// A sparse file of `bytes` (no disk used).
fs::path sparse_file(const std::string& name, off_t bytes) {
  const fs::path path = testutil::temp_dir() / name;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  EXPECT_GE(fd, 0);
  EXPECT_EQ(::ftruncate(fd, bytes), 0);
  ::close(fd);
  return path;
}

/// A PNG signature and IHDR chunk claiming `width` x `height`, and nothing else.
std::string png_header(uint32_t width, uint32_t height) {
  std::string s = "\x89PNG\r\n\x1a\n";
  const auto u32 = [&](uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8)
      s.push_back(static_cast<char>((v >> shift) & 0xFF));
  };
  u32(13);
  s += "IHDR";
  u32(width);
  u32(height);
  s += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit RGB
  u32(0);                                       // CRC (not checked before the size)
  return s;
}

TEST(HostileInputTest, APngHeaderClaiming100000SquaredPixelsIsRefusedBeforeDecoding) {
  const auto path = testutil::write_temp_file("hostile/huge.png", png_header(100000, 100000));
  const double before = core::peak_rss_mb();
  const auto msg = thrown_message<FormatError>([&] { io::read_image_rgb(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("100000x100000"));
  EXPECT_THAT(msg, HasSubstr("at most 16384"));
  EXPECT_LT(core::peak_rss_mb() - before, kMaxGrowthMb);
  // Within each side's limit but too many pixels in all.
  const auto wide = testutil::write_temp_file("hostile/wide.png", png_header(16000, 16000));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_image_rgb(wide); }),
              HasSubstr("pixels in all"));
}

TEST(HostileInputTest, AJpegFrameHeaderClaiming65000SquaredPixelsIsRefused) {
  // SOI, then a baseline SOF0 segment: length 17, precision 8, height, width, 3 components.
  std::string jpeg("\xFF\xD8\xFF\xC0\x00\x11\x08\xFD\xE8\xFD\xE8\x03", 12);
  jpeg += std::string(9, '\x01');
  const auto path = testutil::write_temp_file("hostile/huge.jpg", jpeg);
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_image_rgb(path); }),
              HasSubstr("65000x65000"));
}

TEST(HostileInputTest, AnImageThatIsNeitherPngNorJpegIsRefusedBeforeDecoding) {
  const auto path = testutil::write_temp_file("hostile/image.bmp", "BM" + std::string(64, '\0'));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_image_rgb(path); }),
              HasSubstr("not a PNG or JPEG file"));
}

TEST(HostileInputTest, ASparseScanOfSeveralGigabytesIsRefusedFromItsSize) {
  const off_t bytes = off_t{5} << 30;  // 5 GiB of zeros, a multiple of 16 and of 20
  for (const auto& [name, format] :
       {std::pair{"hostile_sparse.bin", io::CloudFormat::kKitti},
        std::pair{"hostile_sparse.pcd.bin", io::CloudFormat::kNuscenes}}) {
    const fs::path path = sparse_file(name, bytes);
    const double before = core::peak_rss_mb();
    const auto msg = thrown_message<FormatError>([&] { io::read_scan(path, format); });
    EXPECT_THAT(msg, HasSubstr(path.string()));
    EXPECT_THAT(msg, HasSubstr("expected at most 4194304 points"));
    EXPECT_LT(core::peak_rss_mb() - before, kMaxGrowthMb);
    fs::remove(path);
  }
}

TEST(HostileInputTest, ACalibrationFileWithATenMegabyteLineIsRefusedFromItsSize) {
  const fs::path path = testutil::temp_dir() / "hostile_calib.txt";
  {
    std::ofstream out(path);
    out << "P0: " << std::string(10 << 20, '1') << "\n";
  }
  const double before = core::peak_rss_mb();
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_calib(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("expected at most 1048576"));
  EXPECT_LT(core::peak_rss_mb() - before, kMaxGrowthMb);
  // The same bound holds for the pose JSON, and the sequence files have their own.
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_pose_json(path); }),
              HasSubstr("pose JSON"));
  const fs::path poses = sparse_file("hostile_poses.txt", off_t{1} << 30);
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_kitti_poses(poses); }),
              HasSubstr("expected at most 268435456"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_deviations(poses); }),
              HasSubstr("deviation CSV"));
}

TEST(HostileInputTest, AYamlBaseLoopIsNamed) {
  const auto a = testutil::write_temp_file("hostile_loop/a.yaml", "base: b.yaml\n");
  testutil::write_temp_file("hostile_loop/b.yaml", "base: ./a.yaml\n");
  const auto msg = thrown_message<ConfigError>([&] { config::load_config(a); });
  EXPECT_THAT(msg, HasSubstr("`base:` loop"));
  EXPECT_THAT(msg, HasSubstr("a.yaml -> "));
  const auto self = testutil::write_temp_file("hostile_loop/self.yaml", "base: self.yaml\n");
  EXPECT_THAT(thrown_message<ConfigError>([&] { config::load_config(self); }),
              HasSubstr("`base:` loop"));
}

TEST(HostileInputTest, DeepYamlNestingAndHugeConfigsAreRefusedBeforeParsing) {
  const auto deep =
      testutil::write_temp_file("hostile/deep.yaml", "model: " + std::string(100000, '[') + "\n");
  EXPECT_THAT(thrown_message<ConfigError>([&] { config::load_config(deep); }),
              HasSubstr("nested deeper than 64"));
  // Brackets inside quotes and comments do not count.
  const auto quoted = testutil::write_temp_file(
      "hostile/quoted.yaml", "# " + std::string(100, '[') + "\ntrain:\n  seed: 3\n");
  EXPECT_EQ(config::load_config(quoted).train.seed, 3);
  const auto big = testutil::write_temp_file("hostile/big.yaml", std::string(2 << 20, '#'));
  EXPECT_THAT(thrown_message<FormatError>([&] { config::load_config(big); }),
              HasSubstr("expected at most 1048576"));
  // A key that is not a name, and a base that is not a file name.
  const auto key = testutil::write_temp_file("hostile/key.yaml", "? [a, b]\n: 1\n");
  EXPECT_THAT(thrown_message<ConfigError>([&] { config::load_config(key); }),
              HasSubstr("is not a name"));
  const auto base = testutil::write_temp_file("hostile/base.yaml", "base: {a: 1}\n");
  EXPECT_THAT(thrown_message<ConfigError>([&] { config::load_config(base); }),
              HasSubstr("base: expected a file name"));
}

TEST(HostileInputTest, ConfigsWithNetworksOfUnboundedSizeAreRefused) {
  config::CalibConfig cfg;
  cfg.model.d_model = 1 << 20;
  EXPECT_THAT(thrown_message<ConfigError>([&] { cfg.validate(); }),
              HasSubstr("model.d_model = 1048576, expected in [1, 4096]"));
}

// --- the checkpoint archive check ----------------------------------------------------------

/// A minimal stored ZIP with the given entries (name -> bytes), as LibTorch lays one out.
/// Raw deflate (as in ZIP method 8) of `data`.
std::string deflate_raw(const std::string& data) {
  z_stream z{};
  deflateInit2(&z, Z_BEST_COMPRESSION, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&z, static_cast<uLong>(data.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = static_cast<uInt>(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

/// Little-endian bytes.
struct LeBytes {
  std::string s;
  void u16(uint32_t v) {
    s.push_back(static_cast<char>(v & 0xFF));
    s.push_back(static_cast<char>((v >> 8) & 0xFF));
  }
  void u32(uint32_t v) {
    u16(v & 0xFFFF);
    u16(v >> 16);
  }
};

/// What a ZIP entry's local header and its directory entry both hold.
struct ZipFields {
  uint32_t method = 0, crc = 0, packed = 0, unpacked = 0, name_size = 0;
};

/// From the method to the extra field's length: the same run in both headers.
void put_fields(const ZipFields& f, LeBytes* b) {
  b->u16(f.method);
  b->u16(0);  // time
  b->u16(0);  // date
  b->u32(f.crc);
  b->u32(f.packed);
  b->u32(f.unpacked);
  b->u16(f.name_size);
  b->u16(0);  // extra field
}

/// A ZIP archive of the entries, stored, except those named in `deflated` (method 8), whose
/// directory entry claims `unpacked_size` bytes when that is not 0.
std::string make_zip(const std::vector<std::pair<std::string, std::string>>& entries,
                     const std::set<std::string>& deflated = {},
                     uint32_t unpacked_size = 0) {
  LeBytes out, directory;
  for (const auto& [name, data] : entries) {
    const auto offset = static_cast<uint32_t>(out.s.size());
    const bool deflate = deflated.count(name) > 0;
    const std::string bytes = deflate ? deflate_raw(data) : data;
    ZipFields f;
    f.method = deflate ? 8 : 0;
    f.crc = static_cast<uint32_t>(
        crc32(0L, reinterpret_cast<const Bytef*>(data.data()), static_cast<uInt>(data.size())));
    f.packed = static_cast<uint32_t>(bytes.size());
    f.unpacked = deflate && unpacked_size != 0 ? unpacked_size : static_cast<uint32_t>(data.size());
    f.name_size = static_cast<uint32_t>(name.size());
    out.u32(0x04034b50);
    out.u16(20);  // version needed
    out.u16(0);   // flags
    put_fields(f, &out);
    out.s += name + bytes;
    directory.u32(0x02014b50);
    directory.u16(20);  // version made by
    directory.u16(20);  // version needed
    directory.u16(0);   // flags
    put_fields(f, &directory);
    for (int k = 0; k < 3; ++k) directory.u16(0);  // comment, disk, internal attributes
    directory.u32(0);                              // external attributes
    directory.u32(offset);
    directory.s += name;
  }
  const auto dir_offset = static_cast<uint32_t>(out.s.size());
  out.s += directory.s;
  out.u32(0x06054b50);
  out.u16(0);
  out.u16(0);
  out.u16(static_cast<uint32_t>(entries.size()));
  out.u16(static_cast<uint32_t>(entries.size()));
  out.u32(static_cast<uint32_t>(directory.s.size()));
  out.u32(dir_offset);
  out.u16(0);
  return out.s;
}

TEST(ZipCheckTest, AWellFormedArchiveListsItsEntries) {
  const auto path = testutil::write_temp_file(
      "zip/good.pt", make_zip({{"a/data.pkl", "pickle"}, {"a/version", "3\n"}}));
  const auto entries = core::check_zip_archive(path);
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[0].name, "a/data.pkl");
  EXPECT_EQ(entries[0].size, 6u);
  EXPECT_EQ(core::read_file(path).substr(entries[0].data_offset, 6), "pickle");
}

TEST(ZipCheckTest, DeflatedEntriesAreInflatedAndTheirCrcChecked) {
  // LibTorch deflates an archive's TorchScript code (code/__torch__.py); damaged code reaches
  // its parser, which crashes on some (docs/reliability.md).
  std::string code;
  for (int i = 0; i < 2000; ++i) code += "class Net(Module):\n  __parameters__ = [\"w\", ]\n";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"a/data.pkl", "pickle"}, {"a/code/__torch__.py", code}, {"a/version", "3\n"}};
  const std::string good = make_zip(files, {"a/code/__torch__.py"});
  ASSERT_LT(good.size(), code.size());  // really deflated
  const auto entries = core::check_zip_archive(testutil::write_temp_file("zip/deflated.pt", good));
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[1].size, code.size());
  // One byte of the deflated stream changed, and the sizes claimed wrong both ways.
  std::string damaged = good;
  damaged[good.find("a/code/__torch__.py") + 19 + 40] ^= 0x20;
  const std::string longer =
      make_zip(files, {"a/code/__torch__.py"}, static_cast<uint32_t>(code.size() + 1));
  const std::string shorter =
      make_zip(files, {"a/code/__torch__.py"}, static_cast<uint32_t>(code.size() - 1));
  for (const auto& [name, bytes, expected] :
       std::vector<std::tuple<std::string, std::string, std::string>>{
           {"damaged", damaged, "a/code/__torch__.py"},
           {"longer", longer, "ends after"},
           {"shorter", shorter, "unpacks to more than"}}) {
    const auto path = testutil::write_temp_file("zip/deflated_" + name + ".pt", bytes);
    EXPECT_THAT(thrown_message<FormatError>([&] { core::check_zip_archive(path); }),
                HasSubstr(expected))
        << name;
  }
}

TEST(ZipCheckTest, CorruptArchivesAreRefusedNamingWhatIsWrong) {
  const std::string good = make_zip({{"a/data.pkl", "pickle"}, {"a/version", "3\n"}});
  struct Case {
    std::string name, bytes, expected;
  };
  std::string offset_past_end = good;
  offset_past_end[offset_past_end.size() - 3] = '\x7F';  // directory offset far past the end
  std::string bad_local = good;
  bad_local[0] = 'X';  // first local header signature
  std::string damaged = good;
  damaged[good.find("pickle")] = 'P';  // one byte of an entry's data
  std::string size_past_end = good;
  // The first directory entry's sizes (offsets 20 and 24 in it) claim 1 GiB.
  const std::size_t dir = good.find("PK\x01\x02");
  for (std::size_t k : {dir + 20, dir + 24}) size_past_end[k + 3] = '\x40';
  const std::vector<Case> cases = {
      {"empty", "", "shorter than a ZIP end record"},
      {"text", std::string(100, 'x'), "no ZIP end-of-directory record"},
      {"truncated", good.substr(0, good.size() - 30), "no ZIP end-of-directory record"},
      {"offset", offset_past_end, "lies past its end record"},
      {"local", bad_local, "no matching local header"},
      {"size", size_past_end, "runs past the data area"},
      {"crc", damaged, "is damaged (CRC-32"},
  };
  for (const auto& c : cases) {
    const auto path = testutil::write_temp_file("zip/" + c.name + ".pt", c.bytes);
    EXPECT_THAT(thrown_message<FormatError>([&] { core::check_zip_archive(path); }),
                HasSubstr(c.expected))
        << c.name;
  }
}

}  // namespace
}  // namespace calibformer
