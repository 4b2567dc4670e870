#pragma once
// Provenance recorded in every output file under /provenance: tool, version (git describe at
// build time), command line, SHA-256 of each input file, resolved parameters (TOML), UTC time.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "cg/io/hdf5.hpp"

namespace cg::io {

struct Provenance {
  std::string tool;
  std::string version;
  std::string command_line;
  std::string parameters;                                   // resolved configuration as TOML text
  std::string utc_time;                                     // ISO 8601, set by make_provenance
  std::vector<std::pair<std::string, std::string>> inputs;  // path, sha256 hex

  void add_input(const std::filesystem::path& p);
  // Same with a SHA-256 (hex) computed elsewhere, e.g. by sha256_file in a background thread.
  void add_input(const std::filesystem::path& p, std::string sha256_hex);
};

Provenance make_provenance(const std::string& tool, const std::vector<std::string>& argv);
void write_provenance(const h5::Group& root, const Provenance& p);
Provenance read_provenance(const h5::Group& root);

// SHA-256 (hex) of a file's content. For files of 8 MiB and more the result is cached in the
// file's extended attribute user.cg.sha256 together with the size and modification time (ns) it
// was computed at, and reused while both are unchanged: a tool re-reading a file pays a stat,
// not a pass over its bytes. A file rewritten to the same size within the file system's
// timestamp granularity, or whose mtime is set back by hand, keeps a stale entry;
// CG_HASH_CACHE=0 hashes every time (and writes no attribute).
std::string sha256_file(const std::filesystem::path& p);
// The writer's seed of that cache for an output it just committed (best effort: never throws).
void seed_sha256(const std::filesystem::path& p) noexcept;
std::string utc_now();
std::string cg_version();

}  // namespace cg::io
