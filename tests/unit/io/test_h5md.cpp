// H5MD writer/reader: bit-for-bit round trip, triclinic boxes, LAMMPS dump h5md layout.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "cg/core/error.hpp"
#include "cg/io/h5md.hpp"
#include "support/testing.hpp"

using cg::testing::TempDir;

namespace {

cg::TrajectoryMeta make_meta(std::size_t n) {
  cg::TrajectoryMeta m;
  m.units = "metal";
  m.timestep = 0.001;
  for (std::size_t i = 0; i < n; ++i) {
    m.id.push_back(static_cast<std::int64_t>(i + 1));
    m.species.push_back(static_cast<std::int32_t>(1 + i % 2));
    m.mass.push_back(i % 2 ? 63.546 : 26.98);
  }
  m.spec = "units = \"metal\"\n";
  m.potential = "style = \"eam\"\n";
  return m;
}

cg::Frame make_frame(std::size_t n, std::int64_t step, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  cg::Frame f;
  f.step = step;
  f.time = 0.001 * static_cast<double>(step);
  f.box.lo = {-1.0, 0.5, 2.0};
  f.box.len = {10.0 + u(rng), 11.0, 12.0};
  f.box.xy = 0.3;
  f.box.xz = -0.2;
  f.box.yz = 0.1;
  for (std::size_t i = 0; i < 3 * n; ++i) {
    f.x.push_back(5 * u(rng));
    f.v.push_back(u(rng) * 1e-3);
    f.image.push_back(static_cast<std::int32_t>(std::lround(3 * u(rng))));
  }
  f.has_thermo = true;
  f.thermo.temperature = 300 + u(rng);
  f.thermo.potential_energy = -3.5 * static_cast<double>(n);
  f.thermo.kinetic_energy = 0.1;
  f.thermo.pressure = 12.5;
  f.thermo.pressure_tensor = {1, 2, 3, 4, 5, 6};
  return f;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

TEST(H5md, RoundTripsBitForBit) {
  TempDir d;
  const std::size_t n = 37;
  std::mt19937_64 rng(7);
  std::vector<cg::Frame> frames;
  for (int k = 0; k < 4; ++k) frames.push_back(make_frame(n, 100 * k, rng));
  {
    cg::io::H5mdWriter w(d / "t.h5", make_meta(n), {});
    for (const auto& f : frames) w.append(f);
    w.finish(cg::io::make_provenance("test", {"test"}));
  }
  cg::io::H5mdReader r(d / "t.h5");
  ASSERT_EQ(r.frames(), frames.size());
  EXPECT_EQ(r.meta().units, "metal");
  EXPECT_EQ(r.meta().id, make_meta(n).id);
  EXPECT_EQ(r.meta().species, make_meta(n).species);
  EXPECT_EQ(r.meta().mass, make_meta(n).mass);
  EXPECT_EQ(r.meta().potential, "style = \"eam\"\n");
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const auto g = r.frame(k);
    const auto& f = frames[k];
    EXPECT_EQ(g.step, f.step);
    EXPECT_EQ(g.time, f.time);
    EXPECT_TRUE(same_bits(g.x, f.x));
    EXPECT_TRUE(same_bits(g.v, f.v));
    EXPECT_EQ(g.image, f.image);
    EXPECT_EQ(g.box.lo, f.box.lo);
    EXPECT_EQ(g.box.len, f.box.len);
    EXPECT_EQ(g.box.xy, f.box.xy);
    EXPECT_EQ(g.box.xz, f.box.xz);
    EXPECT_EQ(g.box.yz, f.box.yz);
    EXPECT_EQ(g.thermo.pressure_tensor, f.thermo.pressure_tensor);
    EXPECT_EQ(g.thermo.temperature, f.thermo.temperature);
  }
  // frame_into reuses one Frame's buffers (out of order, and after a read without velocities)
  // and gives the same frames; reading positions only leaves the velocities empty.
  cg::Frame buf;
  for (const std::size_t k : {2u, 0u, 3u, 3u, 1u}) {
    r.frame_into(k, buf);
    EXPECT_EQ(buf.step, frames[k].step);
    EXPECT_TRUE(same_bits(buf.x, frames[k].x));
    EXPECT_TRUE(same_bits(buf.v, frames[k].v));
    EXPECT_EQ(buf.image, frames[k].image);
    EXPECT_EQ(buf.box.len, frames[k].box.len);
    EXPECT_EQ(buf.thermo.temperature, frames[k].thermo.temperature);
  }
  const double* data = buf.x.data();
  r.frame_into(0, buf);
  EXPECT_EQ(buf.x.data(), data);  // no reallocation
  r.set_read_parts(false, false);
  r.frame_into(2, buf);
  EXPECT_TRUE(buf.v.empty());
  EXPECT_FALSE(buf.has_thermo);
  EXPECT_TRUE(same_bits(buf.x, frames[2].x));
  r.set_read_parts(true, true);
  // Units travel with the data; the box is stored as a 3x3 matrix of row vectors.
  const auto& root = r.root();
  EXPECT_EQ(root.attr_string("unit", "particles/all/position/value"), "Angstrom");
  EXPECT_EQ(root.attr_string("unit", "particles/all/velocity/value"), "Angstrom ps-1");
  EXPECT_EQ(root.attr_ints("version", "h5md"), (std::vector<std::int64_t>{1, 1}));
  const auto edges = root.read_rows<double>("particles/all/box/edges/value", 0, 1);
  EXPECT_EQ(edges[3], frames[0].box.xy);  // row b = (xy, ly, 0)
}

TEST(H5md, RejectsFramesOfTheWrongSize) {
  TempDir d;
  std::mt19937_64 rng(1);
  cg::io::H5mdWriter w(d / "t.h5", make_meta(5), {});
  EXPECT_THROW(w.append(make_frame(4, 0, rng)), cg::Error);
}

TEST(H5md, ReadsLammpsDumpH5mdLayout) {
  // Lay out a file the way LAMMPS' src/H5MD/dump_h5md.cpp does (H5MD 1.0): box edges as a
  // time-dependent 3-vector, time-dependent species, image sharing position's step/time,
  // creator "lammps", no ids, masses or unit attributes.
  TempDir d;
  const std::size_t n = 4, nf = 3;
  {
    auto f = cg::h5::File::create(d / "lmp.h5");
    const auto& root = f.root();
    const auto h = root.create("h5md");
    h.set_attr("version", std::vector<std::int64_t>{1, 0});
    h.create("creator").set_attr("name", std::string("lammps"));
    h.create("author").set_attr("name", std::string("N/A"));
    const auto p = root.create("particles/all");
    const auto box = p.create("box");
    box.set_attr("dimension", std::int64_t{3});
    box.set_attr("boundary", std::vector<std::string>{"periodic", "periodic", "periodic"});
    std::vector<std::int64_t> steps{0, 10, 20};
    std::vector<double> times{0, 0.05, 0.1};
    std::vector<double> edges, pos;
    std::vector<std::int32_t> img, species;
    for (std::size_t k = 0; k < nf; ++k) {
      edges.insert(edges.end(), {5.0, 6.0, 7.0 + static_cast<double>(k)});
      for (std::size_t i = 0; i < n; ++i) {
        pos.insert(pos.end(), {1.0 * static_cast<double>(i), 2.0, 3.0 + static_cast<double>(k)});
        img.insert(img.end(), {0, static_cast<std::int32_t>(k), 0});
        species.push_back(static_cast<std::int32_t>(1 + i % 2));
      }
    }
    for (const std::string el : {"box/edges", "position", "image", "species"}) {
      p.write(el + "/step", steps, {nf});
      p.write(el + "/time", times, {nf});
    }
    p.write("box/edges/value", edges, {nf, 3});
    p.write("position/value", pos, {nf, n, 3});
    p.write("image/value", img, {nf, n, 3});
    p.write("species/value", species, {nf, n});
  }
  cg::io::H5mdReader r(d / "lmp.h5");
  EXPECT_TRUE(r.is_lammps_dump());
  ASSERT_EQ(r.frames(), nf);
  EXPECT_EQ(r.meta().id, (std::vector<std::int64_t>{1, 2, 3, 4}));
  EXPECT_EQ(r.meta().species, (std::vector<std::int32_t>{1, 2, 1, 2}));
  EXPECT_TRUE(r.meta().mass.empty());
  const auto f = r.frame(2);
  EXPECT_EQ(f.step, 20);
  EXPECT_EQ(f.box.len[2], 9.0);
  EXPECT_EQ(f.x[3 * 3 + 2], 5.0);
  EXPECT_EQ(f.image[3 * 1 + 1], 2);
  EXPECT_NEAR(f.unwrapped(1)[1], 2.0 + 2 * 6.0, 1e-15);
}
