#pragma once
// cg-body's configuration keys (cg/core/config_keys.hpp).
#include "cg/core/config_keys.hpp"

namespace cg::body {

const KeyTable& config_keys();

}  // namespace cg::body
