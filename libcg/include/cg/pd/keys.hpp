#pragma once
// cg-pd's configuration keys (cg/core/config_keys.hpp).
#include "cg/core/config_keys.hpp"

namespace cg::pd {

const KeyTable& config_keys();

}  // namespace cg::pd
