// HDF5 RAII layer, atomic outputs and provenance.
#include <gtest/gtest.h>

#include <fstream>

#include "cg/core/error.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/io/hdf5.hpp"
#include "cg/io/provenance.hpp"
#include "support/testing.hpp"

namespace h5 = cg::h5;
using cg::testing::TempDir;

TEST(Hdf5, DatasetsAndAttributesRoundTrip) {
  TempDir d;
  const auto p = d / "a.h5";
  {
    auto f = h5::File::create(p);
    const auto g = f.root().create("x/y");
    g.write("v", std::vector<double>{1.5, -2.25, 3e-300, 6}, {2, 2}, "Angstrom");
    g.write("i", std::vector<std::int64_t>{1, 2, 3});
    g.write_string("s", "hello");
    g.write_strings("ss", {"a", "bc"});
    g.set_attr("n", std::int64_t{42});
    g.set_attr("names", std::vector<std::string>{"periodic", "none"});
    h5::Appendable<double> app(g, "grow", {3}, "eV");
    for (int k = 0; k < 5; ++k) app.append(std::vector<double>{1.0 * k, 2.0 * k, 3.0 * k});
  }
  auto f = h5::File::open_read(p);
  const auto g = f.root().open("x/y");
  std::vector<hsize_t> dims;
  EXPECT_EQ(g.read<double>("v", &dims), (std::vector<double>{1.5, -2.25, 3e-300, 6}));
  EXPECT_EQ(dims, (std::vector<hsize_t>{2, 2}));
  EXPECT_EQ(g.attr_string("unit", "v"), "Angstrom");
  EXPECT_EQ(g.read<std::int64_t>("i"), (std::vector<std::int64_t>{1, 2, 3}));
  EXPECT_EQ(g.read_string("s"), "hello");
  EXPECT_EQ(g.read_strings("ss"), (std::vector<std::string>{"a", "bc"}));
  EXPECT_EQ(g.attr_int("n"), 42);
  EXPECT_EQ(g.attr_strings("names"), (std::vector<std::string>{"periodic", "none"}));
  EXPECT_EQ(g.info("grow").dims, (std::vector<hsize_t>{5, 3}));
  EXPECT_EQ(g.read_rows<double>("grow", 3, 1), (std::vector<double>{3, 6, 9}));
  EXPECT_THROW((void)g.read<double>("absent"), cg::Error);
}

TEST(Hdf5, RejectsNonHdf5AndTruncatedFiles) {
  TempDir d;
  d.write("text.h5", "this is not HDF5\n");
  try {
    (void)h5::File::open_read(d / "text.h5");
    FAIL();
  } catch (const cg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("text.h5: not an HDF5 file"), std::string::npos) << e.what();
  }
  {
    auto f = h5::File::create(d / "full.h5");
    f.root().write("big", std::vector<double>(100000, 1.0), {100000});
  }
  std::filesystem::copy_file(d / "full.h5", d / "cut.h5");
  std::filesystem::resize_file(d / "cut.h5", std::filesystem::file_size(d / "full.h5") / 2);
  EXPECT_THROW(
      {
        auto f = h5::File::open_read(d / "cut.h5");
        (void)f.root().read<double>("big");
      },
      cg::Error);
  EXPECT_THROW((void)h5::File::open_read(d / "missing.h5"), cg::Error);
}

TEST(AtomicOutput, NothingUnderTheFinalNameUntilCommit) {
  TempDir d;
  const auto final_path = d / "out.h5";
  {
    cg::io::AtomicOutput out(final_path);
    std::ofstream(out.temp_path()) << "partial";
    EXPECT_FALSE(std::filesystem::exists(final_path));
    // destroyed without commit: the temporary goes away too
  }
  EXPECT_TRUE(cg::testing::list_dir(d.path()).empty());
  {
    cg::io::AtomicOutput out(final_path);
    std::ofstream(out.temp_path()) << "complete";
    out.commit();
  }
  EXPECT_EQ(cg::testing::read_text(final_path), "complete");
  EXPECT_EQ(cg::testing::list_dir(d.path()).size(), 1u);
  EXPECT_THROW(cg::io::AtomicOutput(d / "no/such/dir/out.h5"), cg::Error);
}

TEST(Provenance, RecordsHashesAndRoundTrips) {
  TempDir d;
  d.write("in.txt", "abc");
  auto p = cg::io::make_provenance("cg-test", {"cg-test", "-o", "x y.h5"});
  p.parameters = "a = 1\n";
  p.add_input(d / "in.txt");
  // SHA-256("abc"), FIPS 180-2 test vector.
  EXPECT_EQ(p.inputs.at(0).second, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  {
    auto f = h5::File::create(d / "p.h5");
    cg::io::write_provenance(f.root(), p);
  }
  auto f = h5::File::open_read(d / "p.h5");
  const auto q = cg::io::read_provenance(f.root());
  EXPECT_EQ(q.tool, "cg-test");
  EXPECT_EQ(q.command_line, "cg-test -o 'x y.h5'");
  EXPECT_EQ(q.parameters, "a = 1\n");
  EXPECT_EQ(q.inputs, p.inputs);
  EXPECT_EQ(q.utc_time.size(), 20u);  // 2026-12-13T09:00:00Z
  EXPECT_FALSE(q.version.empty());
}
