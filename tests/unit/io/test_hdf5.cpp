// HDF5 RAII layer, atomic outputs and provenance.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/xattr.h>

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

namespace {

// The hash-cache attribute as sha256_file stores it, or "" when the file has none.
std::string hash_attribute(const std::filesystem::path& p) {
  char buf[256];
  const ssize_t n = getxattr(p.c_str(), "user.cg.sha256", buf, sizeof buf);
  return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
}

// SHA-256 of one million 'a' (FIPS 180-2, appendix B.3).
constexpr const char* kMillionA = "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0";

}  // namespace

TEST(Provenance, HashCacheFollowsTheFilesSizeAndMtime) {
  TempDir d;
  // Below 8 MiB: hashed every time, never marked (FIPS 180-2 B.3, one million 'a').
  d.write("small.bin", std::string(1000000, 'a'));
  EXPECT_EQ(cg::io::sha256_file(d / "small.bin"), kMillionA);
  EXPECT_TRUE(hash_attribute(d / "small.bin").empty());

  // 9 MiB: the reference hashes come from coreutils' sha256sum.
  const auto p = d / "in.bin";
  const std::string A(9u << 20, 'a');
  std::string B = A;
  B[5u << 20] = 'b';
  auto reference = [&] { return cg::testing::run("sha256sum " + p.string()).out.substr(0, 64); };
  d.write("in.bin", A);
  const std::string ha = reference();
  if (setxattr((d / "small.bin").c_str(), "user.cg.probe", "1", 1, 0) != 0)
    GTEST_SKIP() << "no user extended attributes on this file system";
  EXPECT_EQ(cg::io::sha256_file(p), ha);
  EXPECT_EQ(hash_attribute(p).substr(0, 3), "v1 ");
  EXPECT_EQ(cg::io::sha256_file(p), ha);  // the cached value

  // A new content of the same size: the mtime moves, the cache misses and the new hash is right.
  struct stat st {};
  ASSERT_EQ(stat(p.c_str(), &st), 0);
  d.write("in.bin", B);
  const timespec later[2] = {st.st_atim, {st.st_mtim.tv_sec + 5, st.st_mtim.tv_nsec}};
  ASSERT_EQ(utimensat(AT_FDCWD, p.c_str(), later, 0), 0);
  const std::string hb = reference();
  EXPECT_NE(hb, ha);
  EXPECT_EQ(cg::io::sha256_file(p), hb);
  EXPECT_EQ(cg::io::sha256_file(p), hb);

  // The documented bet: the same size with the mtime set back by hand keeps the old entry...
  d.write("in.bin", A);
  EXPECT_EQ(cg::io::sha256_file(p), ha);
  ASSERT_EQ(stat(p.c_str(), &st), 0);
  const timespec hashed_at[2] = {st.st_atim, st.st_mtim};
  d.write("in.bin", B);
  ASSERT_EQ(utimensat(AT_FDCWD, p.c_str(), hashed_at, 0), 0);
  EXPECT_EQ(cg::io::sha256_file(p), ha);
  // ...and CG_HASH_CACHE=0 reads the bytes.
  setenv("CG_HASH_CACHE", "0", 1);
  EXPECT_EQ(cg::io::sha256_file(p), hb);
  unsetenv("CG_HASH_CACHE");

  // A forged or damaged attribute is never returned as a hash.
  const std::string bad = "v1 garbage";
  ASSERT_EQ(setxattr(p.c_str(), "user.cg.sha256", bad.data(), bad.size(), 0), 0);
  EXPECT_EQ(cg::io::sha256_file(p), hb);
  EXPECT_THROW(cg::io::sha256_file(d / "missing.bin"), cg::Error);
}

TEST(Hdf5, CloseIsFinalWhileHandlesLive) {
  // A writer closes, then commits (fsync, rename): the file must be closed at that point even if
  // a Group handle outlives close(), or HDF5 rewrites the superblock after the commit.
  TempDir d;
  auto f = h5::File::create(d / "c.h5");
  const auto g = f.root().create("params");
  g.write("v", std::vector<double>{1, 2, 3});
  f.close();
  EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_FILE), 0);
  EXPECT_THROW(g.write("w", std::vector<double>{4}), cg::Error);  // a stale handle fails loudly
  EXPECT_EQ(h5::File::open_read(d / "c.h5").root().read<double>("params/v"), (std::vector<double>{1, 2, 3}));
}
