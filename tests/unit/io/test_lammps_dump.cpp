// LAMMPS text dump and data file readers.
#include <gtest/gtest.h>
#include <zlib.h>

#include "cg/core/error.hpp"
#include "cg/io/lammps_dump.hpp"
#include "support/testing.hpp"

using cg::testing::TempDir;

namespace {

const char* kOrtho =
    "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp pp\n"
    "0 10\n0 10\n0 10\n"
    "ITEM: ATOMS vx type x id y z ix iy iz vy vz\n"
    "0.1 1 1.5 3 2.5 3.5 0 1 -1 0.2 0.3\n"
    "0.4 2 4.5 1 5.5 6.5 1 0 0 0.5 0.6\n"
    "0.7 1 7.5 2 8.5 9.5 0 0 2 0.8 0.9\n";

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const cg::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(LammpsDump, AnyColumnOrderSortedById) {
  TempDir d;
  d.write("a.dump", kOrtho);
  cg::io::DumpReader r(d / "a.dump");
  auto f = r.next();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->frame.step, 100);
  EXPECT_EQ(f->id, (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_EQ(f->species, (std::vector<std::int32_t>{2, 1, 1}));
  EXPECT_EQ(f->frame.x[0], 4.5);
  EXPECT_EQ(f->frame.v[8], 0.3);  // atom 3 vz
  EXPECT_EQ(f->frame.image, (std::vector<std::int32_t>{1, 0, 0, 0, 0, 2, 0, 1, -1}));
  EXPECT_FALSE(r.next());
}

TEST(LammpsDump, UnwrappedAndScaledGiveTheSameWrappedState) {
  TempDir d;
  // Atom at unwrapped x = 12.5 in a 10-wide box: wrapped 2.5 with image 1; triclinic xy = 1.
  d.write("u.dump",
          "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp pp\n"
          "0 11 1\n0 10 0\n0 10 0\nITEM: ATOMS id type xu yu zu\n1 1 12.5 1 1\n");
  d.write("s.dump",
          "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp pp\n"
          "0 11 1\n0 10 0\n0 10 0\nITEM: ATOMS id type xs ys zs ix iy iz\n1 1 0.24 0.1 0.1 1 0 0\n");
  auto u = cg::io::DumpReader(d / "u.dump").next();
  auto s = cg::io::DumpReader(d / "s.dump").next();
  ASSERT_TRUE(u && s);
  EXPECT_EQ(u->frame.box.len[0], 10.0);  // bounding box 0..11 with xy = 1 -> lx = 10
  EXPECT_EQ(u->frame.image[0], 1);
  EXPECT_NEAR(u->frame.x[0], 2.5, 1e-12);
  EXPECT_NEAR(s->frame.x[0], 2.5, 1e-12);
  EXPECT_NEAR(u->frame.unwrapped(0)[0], 12.5, 1e-12);
  EXPECT_NEAR(s->frame.unwrapped(0)[0], 12.5, 1e-12);
}

TEST(LammpsDump, ReadsGzip) {
  TempDir d;
  gzFile gz = gzopen((d / "a.dump.gz").c_str(), "wb");
  gzputs(gz, kOrtho);
  gzputs(gz, kOrtho);
  gzclose(gz);
  cg::io::DumpReader r(d / "a.dump.gz");
  int n = 0;
  while (r.next()) ++n;
  EXPECT_EQ(n, 2);
}

TEST(LammpsDump, MissingColumnAndChangingAtomCountAreLocated) {
  TempDir d;
  d.write("nox.dump",
          "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
          "ITEM: ATOMS id type x y\n1 1 0.5 0.5\n");
  auto m1 = error_of([&] { (void)cg::io::DumpReader(d / "nox.dump").next(); });
  EXPECT_NE(m1.find("nox.dump:9"), std::string::npos) << m1;
  EXPECT_NE(m1.find("position columns"), std::string::npos) << m1;
  std::string two = kOrtho;
  two +=
      "ITEM: TIMESTEP\n200\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\n"
      "ITEM: ATOMS id type x y z\n1 1 1 1 1\n2 1 2 2 2\n";
  d.write("grow.dump", two);
  cg::io::DumpReader r(d / "grow.dump");
  ASSERT_TRUE(r.next());
  auto m2 = error_of([&] { (void)r.next(); });
  EXPECT_NE(m2.find("grow.dump:16"), std::string::npos) << m2;
  EXPECT_NE(m2.find("atom count changes"), std::string::npos) << m2;
}

TEST(LammpsData, ReadsMasses) {
  TempDir d;
  d.write("s.data",
          "LAMMPS data\n\n4 atoms\n2 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\n"
          "Masses\n\n1 26.98 # Al\n2 63.546\n\nAtoms # atomic\n\n1 1 0 0 0\n");
  const auto info = cg::io::read_data_masses(d / "s.data");
  EXPECT_EQ(info.ntypes, 2);
  EXPECT_EQ(info.masses.at(1), 26.98);
  EXPECT_EQ(info.masses.at(2), 63.546);
  d.write("bad.data", "LAMMPS data\n\n2 atom types\n\nMasses\n\n1 1.0\n\n");
  EXPECT_THROW((void)cg::io::read_data_masses(d / "bad.data"), cg::Error);
}

// Found by fuzz_data: without an 'atom types' line a type beyond an int (6666666666) was
// accepted and stored as a wrapped, negative int. It is refused, naming the line and the type.
TEST(LammpsData, RefusesATypeBeyondAnIntWithoutAtomTypes) {
  TempDir d;
  d.write("big.data", "LAMMPS data\n\nMasses\n\n6666666666 3.0\n\n");
  const std::string m = error_of([&] { (void)cg::io::read_data_masses(d / "big.data"); });
  EXPECT_NE(m.find("big.data:5"), std::string::npos) << m;
  EXPECT_NE(m.find("type 6666666666 is outside 1..2147483647"), std::string::npos) << m;
  d.write("max.data", "LAMMPS data\n\nMasses\n\n2147483647 3.0\n\n");
  EXPECT_EQ(cg::io::read_data_masses(d / "max.data").masses.at(2147483647), 3.0);
}
