#pragma once
// cg-rescale's configuration keys (cg/core/config_keys.hpp).
#include "cg/core/config_keys.hpp"

namespace cg::rescale {

const KeyTable& config_keys();

}  // namespace cg::rescale
