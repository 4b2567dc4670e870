// cg-rescale: change the horizon of a grid PD body and report the standard PD parameters.
#include <filesystem>
#include <fstream>
#include <iostream>

#include "app/app.hpp"
#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/rescale/keys.hpp"
#include "cg/rescale/rescale.hpp"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  cg::app::App app("cg-rescale",
                   "Rescale the horizon of a homogenized PD body (docs/theory.md section 5): eps = delta/delta',\n"
                   "W'(Y) = W(E_eps Y), bond-based C'(xi') = eps^(d+2) C(eps xi'). Prints (and with --parameters\n"
                   "writes) the PMB constant c, LPS K and G and, with fracture_energy G0, the critical stretch s0.",
                   "cg-rescale hom.h5 --set horizon=4.8 --set fracture_energy=0.5 -o body3.h5");
  app.add_config();
  app.add_keys(cg::rescale::config_keys());
  app.add_output("", "output body file");
  std::string input, params;
  app.cli().add_option("input", input, "grid body.h5 from cg-homogenize")->required();
  app.cli().add_option("--parameters", params, "also write the PD parameters (TOML) to this file");
  return app.run(argc, argv, [&]() -> int {
    const cg::Config cfg = app.load_config();
    cg::rescale::RescaleOptions opt;
    const cg::body::Body in = cg::body::read_body(input);
    opt.horizon = cfg.has("horizon") ? cfg.get_double("horizon") : 2 * in.horizon;
    if (!cfg.has("horizon"))
      cg::info("cg-rescale: horizon = " + std::to_string(opt.horizon) + " (default: twice the body's, " +
               std::to_string(in.horizon) + ")");
    opt.quadrature = static_cast<int>(cfg.get_int("quadrature"));
    const double G0 = cfg.get_double("fracture_energy");
    const double area = cfg.get_double("area");
    cfg.reject_unknown();
    const cg::body::Body out = cg::rescale::rescale_body(in, opt);
    const auto p = cg::rescale::pd_parameters(out, G0, area);
    auto prov = app.provenance(cfg);
    prov.add_input(input);
    cg::io::AtomicOutput o(fs::absolute(app.output));
    cg::body::write_body(o.temp_path(), out, prov);
    std::unique_ptr<cg::io::AtomicOutput> po;
    if (!params.empty()) {
      po = std::make_unique<cg::io::AtomicOutput>(fs::absolute(params));
      std::ofstream f(po->temp_path());
      f << "# cg-rescale: standard PD parameters of " << app.output << " (docs/theory.md section 5.2)\n" << p.text();
      if (!f) throw cg::Error(params + ": cannot write");
    }
    o.commit();
    if (po) po->commit();
    if (!cg::quiet()) std::cout << p.text();
    cg::info(out.history.back() + " -> " + app.output);
    return 0;
  });
}
