#pragma once
// cg-md's configuration keys (cg/core/config_keys.hpp): the run specification and `cg-md import`.
#include "cg/core/config_keys.hpp"

namespace cg::md {

const KeyTable& spec_keys();
const KeyTable& import_keys();

}  // namespace cg::md
