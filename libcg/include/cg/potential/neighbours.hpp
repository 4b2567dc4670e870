#pragma once
// Half neighbour lists with periodic images for orthogonal and triclinic LAMMPS boxes.
// Each unordered pair {i, j + T} (T a lattice translation) within the cutoff appears once, as
// an entry of atom i = min(i, j) holding j and d = x_j + T - x_i [L] (the physical displacement,
// independent of the image flags of the positions given). Cost O(N) via a cell list in
// fractional coordinates; any cutoff, also longer than the box (more images).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "cg/io/trajectory.hpp"
#include "cg/potential/potential.hpp"

namespace cg::potential {

struct NeighbourList {
  std::vector<std::size_t> offset;  // N+1, entries of atom i are [offset[i], offset[i+1])
  std::vector<std::int32_t> j;      // partner atom
  std::vector<double> d;            // 3 per entry: x_j(image) - x_i [L]
  std::size_t natoms() const { return offset.empty() ? 0 : offset.size() - 1; }
  std::size_t size() const { return j.size(); }
};

// x: 3N positions (wrapped or unwrapped) [L]. Topology::chain lists (k, k+1) in index order
// with the minimum-image displacement, plus (N-1, 0) when the box is periodic in x.
NeighbourList build_neighbours(const Box& box, const std::vector<double>& x, double cutoff,
                               Topology topology = Topology::cutoff);

}  // namespace cg::potential
