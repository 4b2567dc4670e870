#include "cg/io/provenance.hpp"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/stat.h>
#include <sys/xattr.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string_view>
#include <vector>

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

namespace {

// The content-hash cache: an extended attribute on the file itself, "v1 <size> <mtime s> <mtime ns>
// <hex>", valid while the file's size and modification time are those it was hashed at (git's
// index makes the same bet). CG_HASH_CACHE=0 turns it off both ways.
constexpr const char* kHashAttr = "user.cg.sha256";
// Smaller files hash in a few ms and are never given the attribute (configuration files, the
// OS package's potential files).
constexpr off_t kMinCached = off_t{8} << 20;

bool hash_cache_enabled() {
  const char* e = std::getenv("CG_HASH_CACHE");
  return e == nullptr || std::string_view(e) != "0";
}

std::string stat_key(const struct stat& st) {
  return "v1 " + std::to_string(st.st_size) + ' ' + std::to_string(st.st_mtim.tv_sec) + ' ' +
         std::to_string(st.st_mtim.tv_nsec) + ' ';
}

bool same_version(const struct stat& a, const struct stat& b) {
  return a.st_size == b.st_size && a.st_mtim.tv_sec == b.st_mtim.tv_sec && a.st_mtim.tv_nsec == b.st_mtim.tv_nsec &&
         a.st_ino == b.st_ino && a.st_dev == b.st_dev;
}

// The cached hash when the attribute's key matches the file's stat, else "".
std::string cached_hash(int fd, const struct stat& st) {
  char buf[256];
  const ssize_t n = fgetxattr(fd, kHashAttr, buf, sizeof buf);
  if (n <= 0) return {};
  const std::string_view v(buf, static_cast<std::size_t>(n));
  const std::string key = stat_key(st);
  if (v.size() != key.size() + 64 || v.substr(0, key.size()) != key) return {};
  const auto hex = v.substr(key.size());
  if (hex.find_first_not_of("0123456789abcdef") != std::string_view::npos) return {};
  return std::string(hex);
}

std::string hash_fd(int fd, const std::filesystem::path& p) {
  posix_fadvise(fd, 0, 0, POSIX_FADV_SEQUENTIAL);
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr);
  std::vector<char> buf(1 << 20);
  for (;;) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw Error(p.string() + ": read error while hashing: " + std::strerror(errno));
    if (n == 0) break;
    EVP_DigestUpdate(ctx.get(), buf.data(), static_cast<std::size_t>(n));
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

struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

std::string sha256_file(const std::filesystem::path& p) {
  const Fd f{::open(p.c_str(), O_RDONLY | O_CLOEXEC)};
  if (f.fd < 0) throw Error(p.string() + ": cannot open to hash: " + std::strerror(errno));
  struct stat before {};
  if (::fstat(f.fd, &before) != 0) throw Error(p.string() + ": cannot stat to hash: " + std::strerror(errno));
  const bool cache = hash_cache_enabled() && S_ISREG(before.st_mode) && before.st_size >= kMinCached;
  if (cache) {
    auto hit = cached_hash(f.fd, before);
    if (!hit.empty()) return hit;
  }
  std::string hex = hash_fd(f.fd, p);
  struct stat after {};
  // Cached only when the file did not change while it was read; a file system without user
  // attributes, or a file this process may not change, is simply hashed again next time.
  if (cache && ::fstat(f.fd, &after) == 0 && same_version(before, after)) {
    const std::string v = stat_key(after) + hex;
    (void)fsetxattr(f.fd, kHashAttr, v.data(), v.size(), 0);
  }
  return hex;
}

void seed_sha256(const std::filesystem::path& p) noexcept {
  try {
    struct stat st {};
    if (hash_cache_enabled() && ::stat(p.c_str(), &st) == 0 && st.st_size >= kMinCached) (void)sha256_file(p);
  } catch (...) {  // a seed is an optimisation: the reader hashes the file itself
  }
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
