// Known-answer tests of the byte formats every output relies on: SHA-256 (the scene hash of
// run.json and the manifests) against the FIPS 180-4 example vectors, and the JSON writer's
// layout, escapes and numbers against hand-written text.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "engine/base/json.h"
#include "engine/base/sha256.h"

namespace flashcov {
namespace {

TEST(Sha256, FipsExampleVectors) {
  // FIPS 180-4 / the NIST examples: "abc", the empty message, the two-block 448-bit message,
  // and one million 'a' (16 k blocks: the length encoding and the block loop).
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, EveryLengthAroundTheBlockPaddingDiffers) {
  // 55, 56 and 64 bytes are the padding's edge cases (the length no longer fits the block).
  std::string last;
  for (std::size_t n = 50; n <= 70; ++n) {
    const std::string h = Sha256Hex(std::string(n, 'x'));
    EXPECT_EQ(h.size(), 64u);
    EXPECT_NE(h, last) << n;
    last = h;
  }
}

TEST(JsonWriter, LayoutEscapesAndNumbers) {
  JsonWriter w;
  w.BeginObject();
  w.Key("name").String("a \"quoted\" \\ path\n\t\x01");
  w.Key("n").Number(0.1);
  w.Key("big").Number(1e300);
  w.Key("neg_zero").Number(-0.0);
  w.Key("int").Int(-42);
  w.Key("inf").NumberOrNull(INFINITY);
  w.Key("ok").Bool(true);
  w.Key("none").Null();
  const double xyz[3] = {1, -2.5, 3e-7};
  w.Key("xyz").NumberArray(xyz, 3);
  w.Key("list").BeginArray().Int(1).BeginObject().EndObject().BeginArray().EndArray().EndArray();
  w.EndObject();
  EXPECT_EQ(w.str(),
            "{\n"
            "  \"name\": \"a \\\"quoted\\\" \\\\ path\\n\\t\\u0001\",\n"
            "  \"n\": 0.1,\n"
            "  \"big\": 1e+300,\n"
            "  \"neg_zero\": 0,\n"
            "  \"int\": -42,\n"
            "  \"inf\": null,\n"
            "  \"ok\": true,\n"
            "  \"none\": null,\n"
            "  \"xyz\": [1, -2.5, 3e-07],\n"
            "  \"list\": [\n"
            "    1,\n"
            "    {},\n"
            "    []\n"
            "  ]\n"
            "}\n");
}

TEST(JsonWriter, NumbersRoundTripInTheShortestForm) {
  for (double x : {0.1, 1.0 / 3, 2.0 / 3e-9, 123456789.123456789, 5e-324, 1.7976931348623157e308}) {
    const std::string s = FormatNumber(x);
    EXPECT_EQ(std::strtod(s.c_str(), nullptr), x) << s;
    EXPECT_LE(s.size(), 24u) << s;
  }
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(FormatNumber(100), "100");
}

}  // namespace
}  // namespace flashcov
