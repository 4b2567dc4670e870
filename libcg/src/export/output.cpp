#include "cg/export/output.hpp"

#include <cstdio>
#include <sstream>

#include "cg/core/error.hpp"

namespace cg::exporter {

OutputSet::OutputSet(std::filesystem::path dir) : dir_(std::filesystem::absolute(std::move(dir))) {
  std::error_code ec;
  if (std::filesystem::exists(dir_, ec)) {
    if (!std::filesystem::is_directory(dir_, ec)) throw Error(dir_.string() + ": exists and is not a folder");
    return;
  }
  created_ = std::filesystem::create_directories(dir_, ec);
  if (ec) throw Error(dir_.string() + ": cannot create the output folder (" + ec.message() + ")");
}

OutputSet::~OutputSet() {
  if (committed_) return;
  outs_.clear();  // removes the temporaries
  std::error_code ec;
  if (created_) std::filesystem::remove(dir_, ec);  // only when empty
}

const std::filesystem::path& OutputSet::add(const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos)
    throw Error("OutputSet: '" + name + "' is not a plain file name");
  outs_.push_back(std::make_unique<io::AtomicOutput>(dir_ / name));
  return outs_.back()->temp_path();
}

void OutputSet::commit() {
  for (const auto& o : outs_) {
    std::error_code ec;
    if (!std::filesystem::exists(o->temp_path(), ec)) throw Error(o->final_path().string() + ": nothing was written");
  }
  for (const auto& o : outs_) o->commit();
  committed_ = true;
}

std::vector<std::filesystem::path> OutputSet::final_paths() const {
  std::vector<std::filesystem::path> p;
  for (const auto& o : outs_) p.push_back(o->final_path());
  return p;
}

std::string text_header(const io::Provenance& p, const std::string& comment) {
  std::ostringstream o;
  o << comment << "written by " << p.tool << ' ' << p.version << " at " << p.utc_time << '\n';
  o << comment << "command: " << p.command_line << '\n';
  for (const auto& [path, sha] : p.inputs) o << comment << "input: " << path << " sha256 " << sha << '\n';
  std::istringstream params(p.parameters);
  for (std::string line; std::getline(params, line);)
    if (!line.empty()) o << comment << "parameter: " << line << '\n';
  return o.str();
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void check_written(const std::ostream& o, const std::filesystem::path& path) {
  if (!o) throw Error(path.string() + ": write failed");
}

}  // namespace cg::exporter
