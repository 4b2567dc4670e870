#pragma once
// cg-dispersion's configuration keys (cg/core/config_keys.hpp).
#include "cg/core/config_keys.hpp"

namespace cg::dispersion {

const KeyTable& config_keys();

}  // namespace cg::dispersion
