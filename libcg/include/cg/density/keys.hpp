#pragma once
// cg-density's configuration keys (cg/core/config_keys.hpp), and the kernel's keys under any
// prefix (cg-pd's PD stress field declares them under "stress_field.kernel.").
#include <string>
#include <vector>

#include "cg/core/config_keys.hpp"

namespace cg::density {

const KeyTable& config_keys();
// The keys Kernel::from_config reads below `prefix` ("kernel."); `radius_default` says what the
// caller gives as the default radius.
std::vector<Key> kernel_keys(const std::string& prefix, const std::string& radius_default);

}  // namespace cg::density
