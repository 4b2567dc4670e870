// cg-homogenize: smooth a PD body with a weighting function and re-discretize it on a node grid.
#include <filesystem>
#include <string>

#include "app/app.hpp"
#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "cg/homogenize/keys.hpp"
#include "cg/homogenize/weighting.hpp"
#include "cg/io/atomic_file.hpp"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  cg::app::App app(
      "cg-homogenize",
      "Homogenize a PD body (docs/theory.md section 4): rho_bar = phi * rho, W_bar = phi * W over an averaging\n"
      "region, on a node grid of spacing h (may exceed the lattice constant). Total mass and the strain\n"
      "energy of every homogeneous deformation are kept exactly.",
      "cg-homogenize body.h5 --set spacing=1.5874 --set weighting.kind=cubic_spline -o hom.h5");
  app.add_config();
  app.add_keys(cg::homogenize::config_keys());
  app.add_list("weightings", "list the weighting functions and exit",
               [] { return cg::homogenize::Weighting::registry().list(); });
  app.add_output("", "output body file");
  std::string input;
  app.cli().add_option("input", input, "body.h5 from cg-body")->required();
  return app.run(argc, argv, [&]() -> int {
    const cg::Config cfg = app.load_config();
    const cg::body::Body in = cg::body::read_body(input);
    const int dim = in.dimension;
    // A number or a list of `dim` numbers.
    auto per_dim = [&](const std::string& key, const std::vector<double>& fallback) {
      std::vector<double> v = cfg.has(key) ? cfg.get_double_or_doubles(key) : fallback;
      if (v.size() == 1) v.assign(static_cast<std::size_t>(dim), v[0]);
      if (static_cast<int>(v.size()) != dim)
        cfg.fail(key, "needs 1 or " + std::to_string(dim) + " values for a " + std::to_string(dim) + "D body");
      return v;
    };
    std::vector<std::string> defaults;  // printed once the configuration is known to be valid
    const auto h0 = cg::homogenize::default_spacing(in);
    const std::vector<double> spacing = per_dim("spacing", std::vector<double>(h0.begin(), h0.begin() + dim));
    if (!cfg.has("spacing")) {
      std::string t;
      for (const double h : spacing) t += (t.empty() ? "" : ", ") + std::to_string(h);
      defaults.push_back("spacing = " + t +
                         " (default: the box in whole cells of about 4 atoms per node in 3D, 2 in 1D/2D)");
    }
    const std::string kind = cfg.get_choice("weighting.kind");
    // Default region: two node spacings, so that every atom is shared by the 2^d nodes around it
    // and every node receives mass whatever the atoms' positions; with one spacing, the direct
    // sums give each off-grid atom to its nearest node alone (node masses 0..7 atoms measured on
    // the default T* = 0.1 case, one node empty).
    // (capped at a periodic box's length: the region may not be wider than the box)
    std::vector<double> twice = spacing;
    for (int d = 0; d < dim; ++d) {
      const auto u = static_cast<std::size_t>(d);
      twice[u] = in.box.periodic[u] ? std::min(2 * spacing[u], in.box.len[u]) : 2 * spacing[u];
    }
    const std::vector<double> region = per_dim("weighting.region", twice);
    if (!cfg.has("weighting.region")) {
      std::string t;
      for (const double r : region) t += (t.empty() ? "" : ", ") + std::to_string(r);
      defaults.push_back("weighting.region = " + t + " (default: twice the spacing, at most a periodic box)");
    }
    std::vector<double> ts, tg;
    if (kind == "table") {
      ts = cfg.get_doubles("weighting.s");
      tg = cfg.get_doubles("weighting.phi");
    }
    cg::homogenize::HomogenizeOptions opt;
    for (int d = 0; d < dim; ++d) opt.spacing[d] = spacing[static_cast<std::size_t>(d)];
    opt.method = cfg.get_choice("method");
    opt.quadrature = static_cast<int>(cfg.get_int("quadrature"));
    cfg.reject_unknown();
    std::array<double, 3> half{1, 1, 1};
    for (int d = 0; d < dim; ++d) half[d] = region[static_cast<std::size_t>(d)] / 2;
    const cg::homogenize::Weighting phi(kind, half, dim, ts, tg);
    for (const auto& d : defaults) cg::info("cg-homogenize: " + d);
    cg::homogenize::HomogenizeReport rep;
    const cg::body::Body out = cg::homogenize::homogenize_body(in, phi, opt, &rep);
    auto prov = app.provenance(cfg);
    prov.add_input(input);
    cg::io::AtomicOutput o(fs::absolute(app.output));
    cg::body::write_body(o.temp_path(), out, prov);
    o.commit();
    cg::info(out.history.back() + " -> " + app.output);
    return 0;
  });
}
