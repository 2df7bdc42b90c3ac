// SHA-256 against the FIPS 180-4 / NIST example vectors, block-boundary lengths and files.
#include "calibformer/core/sha256.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"

#include "testutil/temp_files.h"

namespace calibformer::core {
namespace {

TEST(Sha256Test, MatchesTheNistExampleVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256Test, PiecewiseUpdatesEqualOneUpdateAcrossBlockBoundaries) {
  for (const size_t n : {55u, 56u, 63u, 64u, 65u, 119u, 120u, 128u, 1000u}) {
    std::string text(n, '\0');
    for (size_t i = 0; i < n; ++i) text[i] = static_cast<char>(i * 7 + 3);
    Sha256 h;
    for (size_t i = 0; i < n; i += 13) h.update(text.data() + i, std::min<size_t>(13, n - i));
    EXPECT_EQ(h.hex_digest(), sha256_hex(text)) << n;
  }
}

TEST(Sha256Test, AFileHashesAsItsContentsAndAMissingOneIsNamed) {
  const std::string text(3u << 20, 'x');  // more than one read block
  const auto path = testutil::write_temp_file("sha256/file.bin", text);
  EXPECT_EQ(sha256_file_hex(path), sha256_hex(text));
  EXPECT_TRUE(is_sha256_hex(sha256_hex(text)));
  EXPECT_FALSE(is_sha256_hex("ABC"));
  const auto missing = testutil::temp_dir() / "sha256" / "missing.bin";
  try {
    sha256_file_hex(missing);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr(missing.string()));
  }
}

}  // namespace
}  // namespace calibformer::core
