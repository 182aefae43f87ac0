// The FAP and FDP tables.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "fap/fap_table.hpp"

using namespace eriface;

TEST(FapTable, Has68FapsInOrderWithUniqueNames) {
  auto faps = allFaps();
  ASSERT_EQ(faps.size(), 68u);
  std::set<std::string> names;
  for (size_t i = 0; i < faps.size(); ++i) {
    EXPECT_EQ(faps[i].number, static_cast<int>(i) + 1);
    names.insert(std::string(faps[i].name));
  }
  EXPECT_EQ(names.size(), 68u);
}

TEST(FapTable, KnownEntries) {
  const FapInfo& jaw = fapInfo(3);
  EXPECT_EQ(jaw.name, "open_jaw");
  EXPECT_EQ(jaw.unit, FapUnit::MNS);
  EXPECT_FALSE(jaw.bidirectional);
  EXPECT_EQ(jaw.plusDir, FapDir::Down);
  EXPECT_EQ(jaw.fdp, (FdpId{2, 1}));
  EXPECT_EQ(fapInfo(19).unit, FapUnit::IRISD);
  EXPECT_EQ(fapInfo(37).plusDir, FapDir::Right);
  EXPECT_EQ(fapInfo(38).plusDir, FapDir::Left);
  EXPECT_EQ(fapInfo(49).unit, FapUnit::AU);
  EXPECT_EQ(fapInfo(53).unit, FapUnit::MW);
  EXPECT_EQ(fapInfo(68).fdp, (FdpId{10, 4}));
  EXPECT_EQ(fapByName("raise_l_cornerlip"), 12);
  EXPECT_EQ(fapByName("no_such_fap"), 0);
}

TEST(FapTable, OutOfRangeThrowsWithTheNumber) {
  EXPECT_THROW(fapInfo(0), std::out_of_range);
  try {
    fapInfo(69);
    FAIL();
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("69"), std::string::npos);
  }
}

TEST(FdpTable, Has84PointsWithDenseIndices) {
  auto fdps = allFdps();
  ASSERT_EQ(fdps.size(), 84u);
  for (size_t i = 0; i < fdps.size(); ++i) EXPECT_EQ(fdpDenseIndex(fdps[i]), static_cast<int>(i));
  EXPECT_EQ(fdpDenseIndex({2, 1}), 0);
  EXPECT_EQ(fdpDenseIndex({3, 15}), -1);
  EXPECT_EQ(fdpDenseIndex({12, 1}), -1);
  // Every FAP's feature point is a real one.
  for (const auto& f : allFaps())
    if (f.number > 2) {
      EXPECT_GE(fdpDenseIndex(f.fdp), 0) << f.name;
    }
}

TEST(FapTable, MirrorSwapsSidesAndReversesHorizontalMotion) {
  EXPECT_EQ(mirrorFap(12).number, 13);
  EXPECT_EQ(mirrorFap(12).sign, 1);
  EXPECT_EQ(mirrorFap(13).number, 12);
  EXPECT_EQ(mirrorFap(6).number, 7);  // stretch: +left and +right, both outward
  EXPECT_EQ(mirrorFap(6).sign, 1);
  EXPECT_EQ(mirrorFap(37).number, 38);  // squeeze: +right and +left, both inward
  EXPECT_EQ(mirrorFap(37).sign, 1);
  EXPECT_EQ(mirrorFap(23).number, 24);  // eyeball yaw: both +left, so a mirror flips it
  EXPECT_EQ(mirrorFap(23).sign, -1);
  EXPECT_EQ(mirrorFap(59).number, 60);  // outer lip corner
  EXPECT_EQ(mirrorFap(3).number, 3);
  EXPECT_EQ(mirrorFap(3).sign, 1);
  EXPECT_EQ(mirrorFap(48).sign, 1);     // pitch
  EXPECT_EQ(mirrorFap(49).number, 49);  // yaw
  EXPECT_EQ(mirrorFap(49).sign, -1);
  EXPECT_EQ(mirrorFap(50).sign, -1);  // roll
  EXPECT_EQ(mirrorFap(15).sign, -1);  // shift_jaw
  // A mirror of a mirror is the face itself, for every FAP.
  for (const FapInfo& f : allFaps()) {
    const MirroredFap m = mirrorFap(f.number);
    const MirroredFap back = mirrorFap(m.number);
    EXPECT_EQ(back.number, f.number) << f.name;
    EXPECT_EQ(m.sign * back.sign, 1) << f.name;
    EXPECT_EQ(fapInfo(m.number).unit, f.unit) << f.name;
  }
}
