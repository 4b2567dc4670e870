// LAMMPS unit styles: constants as LAMMPS defines them, and H5MD unit strings.
#include <gtest/gtest.h>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"

TEST(Units, LammpsConstants) {
  EXPECT_EQ(cg::units("lj").boltz, 1.0);
  EXPECT_DOUBLE_EQ(cg::units("metal").boltz, 8.617343e-5);
  EXPECT_DOUBLE_EQ(cg::units("metal").nktv2p, 1.6021765e6);
  EXPECT_DOUBLE_EQ(cg::units("real").mvv2e * cg::units("real").ftm2v, 1.0);
  EXPECT_DOUBLE_EQ(cg::units("si").boltz, 1.3806504e-23);
  EXPECT_THROW(cg::units("cgs2"), cg::UsageError);
}

TEST(Units, StringsFollowH5md) {
  EXPECT_EQ(cg::units("lj").unit(cg::Dim::length), "");
  EXPECT_EQ(cg::units("metal").unit(cg::Dim::length), "Angstrom");
  EXPECT_EQ(cg::units("metal").unit(cg::Dim::velocity), "Angstrom ps-1");
  EXPECT_EQ(cg::units("real").unit(cg::Dim::time), "fs");
  EXPECT_EQ(cg::units("metal").unit(cg::Dim::mass_density), "g mol-1 Angstrom-3");
}
