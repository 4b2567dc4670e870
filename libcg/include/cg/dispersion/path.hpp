#pragma once
// Paths through the Brillouin zone.
//   A wave vector q [1/L] (2 pi included: a plane wave is exp(i q . x)) is given in Cartesian
//   components or in reduced coordinates kr of a real-space cell A (columns a_j [L]):
//     q = 2 pi A^-T kr,   kr_j = a_j . q / (2 pi).
//   Named points of the cubic lattices are reduced coordinates of the conventional cube of side a
//   (so q = 2 pi kr / a); the chain has lattice constant a along x.
//     sc   G (0,0,0)  X (1/2,0,0)  M (1/2,1/2,0)  R (1/2,1/2,1/2)
//     bcc  G  H (1,0,0)  N (1/2,1/2,0)  P (1/2,1/2,1/2)
//     fcc  G  X (1,0,0)  W (1,1/2,0)  K (3/4,3/4,0)  L (1/2,1/2,1/2)  U (1,1/4,1/4)
//     chain G (0)  X (1/2)
//   A path "G-X-W|K-L" joins points by straight segments; "|" starts a new line without moving
//   along k. k [1/L] is the cumulative Cartesian length |dq| along the path (continuing across a
//   break), the abscissa of every dispersion table.
#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace cg::dispersion {

struct SymmetryPoint {
  std::string label;
  Eigen::Vector3d reduced = Eigen::Vector3d::Zero();  // of the conventional cell (2 pi / a units)
};

// sc, bcc, fcc, chain. Throws UsageError for another name.
const std::vector<SymmetryPoint>& named_points(const std::string& lattice);
std::string default_path(const std::string& lattice);
bool is_named_lattice(const std::string& lattice);

// One point sampled on a path.
struct KPoint {
  Eigen::Vector3d q = Eigen::Vector3d::Zero();  // [1/L]
  double k = 0;                                 // cumulative path length [1/L]
  int segment = 0;                              // index into BrillouinPath::segments
  double t = 0;                                 // position along the segment (0..1)
  std::string label;                            // vertex label at t = 0 or 1, else ""
};

struct PathSegment {
  std::string from, to;
  Eigen::Vector3d qa = Eigen::Vector3d::Zero(), qb = Eigen::Vector3d::Zero();  // [1/L]
  double k0 = 0;                                                               // k at qa [1/L]
  bool new_line = false;  // first segment after a '|' (or the first segment)
  double length() const { return (qb - qa).norm(); }
  std::string name() const { return from + "-" + to; }
};

struct PathSpec {
  std::string lattice = "fcc";                     // sc | bcc | fcc | chain | custom
  double a = 0;                                    // conventional lattice constant [L] (named lattices)
  std::string path;                                // "" -> default_path(lattice)
  std::map<std::string, Eigen::Vector3d> points;   // user points (add to / replace named ones)
  std::string coordinates = "reduced";             // of the user points: reduced | cartesian
  Eigen::Matrix3d cell = Eigen::Matrix3d::Zero();  // reduced-coordinate cell (columns); 0 -> a I
  int npoints = 200;
  std::string where = "path";  // names the configuration in messages
};

class BrillouinPath {
 public:
  BrillouinPath() = default;
  explicit BrillouinPath(const PathSpec& spec);

  const std::vector<PathSegment>& segments() const { return segments_; }
  const Eigen::Matrix3d& cell() const { return cell_; }
  const std::string& text() const { return text_; }
  const std::string& lattice() const { return lattice_; }
  double a() const { return a_; }
  double length() const;
  // Reduced coordinates of q in the path's cell.
  Eigen::Vector3d reduced(const Eigen::Vector3d& q) const;
  // n points in total, shared among the segments by length (at least 2 each, both ends included).
  std::vector<KPoint> sample(int n) const;
  // The points of the path commensurate with a periodic box (columns of h [L]): q . h_j in
  // 2 pi Z for the first `dimension` box vectors. Both ends of a segment are included when they
  // qualify; the result is ordered along the path.
  std::vector<KPoint> commensurate(const Eigen::Matrix3d& h, int dimension) const;
  // The high-symmetry vertices (label, k) in path order, breaks as "A|B".
  std::vector<std::pair<std::string, double>> ticks() const;

 private:
  KPoint at(int segment, double t) const;
  std::vector<PathSegment> segments_;
  Eigen::Matrix3d cell_ = Eigen::Matrix3d::Identity();
  std::string text_, lattice_;
  double a_ = 0;
};

}  // namespace cg::dispersion
