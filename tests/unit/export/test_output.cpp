// OutputSet: several files committed together, nothing left when the set dies uncommitted.
#include <gtest/gtest.h>

#include <fstream>

#include "cg/core/error.hpp"
#include "cg/export/output.hpp"
#include "support/testing.hpp"

namespace t = cg::testing;

TEST(exportOutput, AllOrNothing) {
  t::TempDir dir;
  {
    cg::exporter::OutputSet out(dir / "new");
    std::ofstream(out.add("a.txt")) << "a";
    out.add("b.txt");  // never written
    EXPECT_THROW(out.commit(), cg::Error);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "new"));  // created by the set, removed again
  dir.write("old.txt", "old");
  {
    cg::exporter::OutputSet out(dir.path());
    std::ofstream(out.add("a.txt")) << "a";
    std::ofstream(out.add("b.txt")) << "b";
    // dies uncommitted (an exception after writing)
  }
  EXPECT_EQ(t::list_dir(dir.path()), std::vector<std::string>{"old.txt"});
  {
    cg::exporter::OutputSet out(dir.path());
    std::ofstream(out.add("a.txt")) << "a";
    std::ofstream(out.add("b.txt")) << "b";
    out.commit();
  }
  EXPECT_EQ(t::read_text(dir / "a.txt"), "a");
  EXPECT_EQ(t::read_text(dir / "b.txt"), "b");
}
