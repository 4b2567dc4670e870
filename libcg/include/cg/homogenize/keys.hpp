#pragma once
// cg-homogenize's configuration keys (cg/core/config_keys.hpp).
#include "cg/core/config_keys.hpp"

namespace cg::homogenize {

const KeyTable& config_keys();

}  // namespace cg::homogenize
