#pragma once
// cg-export's configuration keys (cg/core/config_keys.hpp): one table per export kind.
#include "cg/core/config_keys.hpp"

namespace cg::exporter {

const KeyTable& config_keys();

}  // namespace cg::exporter
