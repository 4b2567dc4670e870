#include "app/app.hpp"
int main(int argc, char** argv) {
  cg::app::App app("cg-md", "Run LAMMPS and store the trajectory as H5MD", "cg-md -c spec.toml -o traj.h5");
  app.add_config();
  app.add_output("traj.h5");
  return app.run(argc, argv, [&] { return 0; }, true);
}
