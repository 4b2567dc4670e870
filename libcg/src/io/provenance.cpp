#include "cg/io/provenance.hpp"

#include <openssl/evp.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <memory>

#include "cg/core/error.hpp"
#include "cg/version.hpp"

namespace cg::io {

std::string cg_version() { return CG_VERSION; }

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string sha256_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Error(p.string() + ": cannot open to hash");
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr);
  std::array<char, 1 << 16> buf;
  while (in) {
    in.read(buf.data(), buf.size());
    EVP_DigestUpdate(ctx.get(), buf.data(), static_cast<std::size_t>(in.gcount()));
  }
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx.get(), md, &len);
  std::string hex;
  char b[3];
  for (unsigned i = 0; i < len; ++i) {
    std::snprintf(b, sizeof b, "%02x", md[i]);
    hex += b;
  }
  return hex;
}

void Provenance::add_input(const std::filesystem::path& p) { add_input(p, sha256_file(p)); }

void Provenance::add_input(const std::filesystem::path& p, std::string sha256_hex) {
  inputs.emplace_back(std::filesystem::absolute(p).lexically_normal().string(), std::move(sha256_hex));
}

Provenance make_provenance(const std::string& tool, const std::vector<std::string>& argv) {
  Provenance p;
  p.tool = tool;
  p.version = cg_version();
  for (const auto& a : argv) {
    if (!p.command_line.empty()) p.command_line += ' ';
    const bool quote = a.find_first_of(" \t'\"") != std::string::npos || a.empty();
    p.command_line += quote ? "'" + a + "'" : a;
  }
  p.utc_time = utc_now();
  return p;
}

void write_provenance(const h5::Group& root, const Provenance& p) {
  const h5::Group g = root.require("provenance");
  g.set_attr("tool", p.tool);
  g.set_attr("version", p.version);
  g.set_attr("command_line", p.command_line);
  g.set_attr("utc_time", p.utc_time);
  g.write_string("parameters", p.parameters);
  std::vector<std::string> paths, hashes;
  for (const auto& [path, hash] : p.inputs) {
    paths.push_back(path);
    hashes.push_back(hash);
  }
  g.write_strings("input_files", paths);
  g.write_strings("input_sha256", hashes);
}

Provenance read_provenance(const h5::Group& root) {
  const h5::Group g = root.open("provenance");
  Provenance p;
  p.tool = g.attr_string("tool");
  p.version = g.attr_string("version");
  p.command_line = g.attr_string("command_line");
  p.utc_time = g.attr_string("utc_time");
  p.parameters = g.read_string("parameters");
  const auto paths = g.read_strings("input_files");
  const auto hashes = g.read_strings("input_sha256");
  for (std::size_t i = 0; i < paths.size() && i < hashes.size(); ++i) p.inputs.emplace_back(paths[i], hashes[i]);
  return p;
}

}  // namespace cg::io
