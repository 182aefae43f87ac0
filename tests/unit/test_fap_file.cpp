// .fap reading and writing: round trip, tolerated variants, and malformed files.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "fap/fap_file.hpp"

using namespace eriface;

namespace {

std::string mask(std::initializer_list<int> faps, int tokens = 68) {
  std::string s;
  for (int i = 1; i <= tokens; ++i) {
    bool on = false;
    for (int f : faps) on |= f == i;
    s += (on ? "1" : "0");
    s += i < tokens ? " " : "\n";
  }
  return s;
}

FapSequence parse(const std::string& text) {
  std::istringstream in(text);
  return readFap(in, "test.fap");
}

std::string errorOf(const std::string& text) {
  try {
    parse(text);
  } catch (const FapFormatError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(FapFile, RoundTrip) {
  FapSequence seq;
  seq.name = "round trip";
  seq.fps = 25;
  for (int i = 0; i < 5; ++i) {
    FapFrame f;
    f.set(3, 100.0f * i);
    f.set(19, -50.0f + i);
    f.set(48, 12345.0f);
    if (i == 2) {
      f.mask.set(1);
      f.viseme = {3, 7, 40, 1};
      f.mask.set(2);
      f.expression = {1, 63, 6, 20, 0, 1};
    }
    seq.frames.push_back(f);
  }
  std::stringstream ss;
  writeFap(ss, seq);
  FapSequence back = readFap(ss, "mem");
  ASSERT_EQ(back.frames.size(), 5u);
  EXPECT_DOUBLE_EQ(back.fps, 25);
  EXPECT_EQ(back.name, "round_trip");
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(back.frames[i].mask, seq.frames[i].mask);
    for (int n = 3; n <= 68; ++n) EXPECT_EQ(back.frames[i].get(n), seq.frames[i].get(n)) << n;
  }
  EXPECT_EQ(back.frames[2].viseme.select2, 7);
  EXPECT_EQ(back.frames[2].viseme.blend, 40);
  EXPECT_EQ(back.frames[2].expression.select2, 6);
  EXPECT_EQ(back.frames[2].expression.intensity2, 20);
}

TEST(FapFile, Fap1TakesFourTokensAndFap2Six) {
  auto s = parse("2.1 x 24 1\n" + mask({1, 2, 3}) + "0  1 2 30 0  6 50 0 0 1 0  77\n");
  ASSERT_EQ(s.frames.size(), 1u);
  EXPECT_EQ(s.frames[0].viseme.select1, 1);
  EXPECT_EQ(s.frames[0].expression.select1, 6);
  EXPECT_EQ(s.frames[0].expression.intensity1, 50);
  EXPECT_EQ(s.frames[0].get(3), 77);
}

TEST(FapFile, ToleratesLongMasksCommentsAndCrLf) {
  auto s = parse("# c\r\n2.1 greta 25 2\r\n" + mask({3}, 69) + "0 10\r\n# mid\n" + mask({3}, 70) + "1 20\n");
  ASSERT_EQ(s.frames.size(), 2u);
  EXPECT_EQ(s.frames[1].get(3), 20);
}

TEST(FapFile, ErrorsNameFileLineAndExpectation) {
  EXPECT_NE(errorOf("").find("empty file"), std::string::npos);
  EXPECT_NE(errorOf("0 0 1\n").find("test.fap:1: expected the header"), std::string::npos);
  EXPECT_NE(errorOf("2.1 x 24 1\n0 1 0\n").find("test.fap:2: mask line of frame 0: expected at least 68"),
            std::string::npos);
  EXPECT_NE(errorOf("2.1 x 24 1\n" + mask({3, 4}) + "0 5\n").find("test.fap:3: value line of frame 0: expected 3"),
            std::string::npos);
  EXPECT_NE(errorOf("2.1 x 24 1\n" + mask({3}) + "0 x5\n").find("'x5' is not a number"), std::string::npos);
  EXPECT_NE(errorOf("2.1 x 24 2\n" + mask({3}) + "0 5\n").find("promises 2 frames but the file ends after 1"),
            std::string::npos);
  EXPECT_NE(errorOf("2.1 x 24 1\n" + mask({3}, 69).replace(136, 1, "1") + "0 5 6\n").find("FAP 69"), std::string::npos);
  EXPECT_NE(errorOf("2.1 x 24 1\n" + mask({3}).replace(0, 1, "2") + "0 5\n").find("expected 0 or 1"),
            std::string::npos);
  EXPECT_NE(errorOf("2.1 x fast 1\n").find("frame rate 'fast'"), std::string::npos);
  EXPECT_NE(errorOf("2.1 x 24 1\n" + mask({3}) + "0 5\nextra\n").find("unexpected content"), std::string::npos);
}

TEST(FapFile, MissingFileIsAClearError) {
  try {
    readFapFile("/nonexistent/x.fap");
    FAIL();
  } catch (const FapFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.fap: cannot open"), std::string::npos);
  }
}
