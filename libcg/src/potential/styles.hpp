#pragma once
// Internal: constructors of the concrete styles (registry in potential.cpp).
#include <memory>
#include <string>
#include <vector>

#include "cg/potential/potential.hpp"

namespace cg::potential::detail {

std::unique_ptr<Potential> make_lj_cut(double epsilon, double sigma, double cutoff, bool shift);
std::unique_ptr<Potential> make_morse(double d0, double alpha, double r0, double cutoff, bool shift);
std::unique_ptr<Potential> make_harmonic(double spring, double r0);
std::unique_ptr<Potential> make_table(const std::string& file, const std::string& keyword, double cutoff);
// kind: "eam" (funcfl), "eam/alloy" (setfl), "eam/fs"
std::unique_ptr<Potential> make_eam(const std::string& kind, const std::string& file,
                                    const std::vector<std::string>& elements);

}  // namespace cg::potential::detail
