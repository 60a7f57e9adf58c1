#include "experiments/study_fingerprint.hpp"

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "experiments/history.hpp"

namespace lpesim::experiments {

namespace fs = std::filesystem;

namespace {

std::uint64_t fnv1a_of_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot be read");
  std::uint64_t h = 14695981039346656037ull;
  char buf[1 << 16];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(buf[i])) * 1099511628211ull;
    if (!in) break;
  }
  return h;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool holds_a_finished_case(const fs::path& runs) {
  std::error_code ec;
  if (!fs::is_directory(runs, ec)) return false;
  for (const auto& d : fs::directory_iterator(runs, ec))
    if (fs::exists(d.path() / "row.tsv", ec)) return true;
  return false;
}

// The first line where a and b differ, as "a" against "b" (for the message).
std::string first_difference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  while (true) {
    const bool ha = static_cast<bool>(std::getline(sa, la)), hb = static_cast<bool>(std::getline(sb, lb));
    if (!ha && !hb) return "";
    if (!ha) la = "(nothing)";
    if (!hb) lb = "(nothing)";
    if (la != lb) return "'" + la + "' against this study's '" + lb + "'";
  }
}

}  // namespace

std::string study_fingerprint(const std::vector<FingerprintInput>& inputs, bool quick) {
  std::string out;
  char hex[24];
  for (const auto& in : inputs) {
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a_of_file(in.path)));
    out += in.label + " " + fs::path(in.path).filename().string() + " " + hex + "\n";
  }
  out += std::string("quick ") + (quick ? "true" : "false") + "\n";
  return out;
}

std::string claim_study_dir(const std::string& dir, const std::string& fp) {
  const fs::path file = fs::path(dir) / "fingerprint.txt";
  if (holds_a_finished_case(fs::path(dir) / "runs")) {
    if (!fs::exists(file))
      return dir + " holds finished cases of a study without a fingerprint.txt (an older lpesim's), which this "
             "study cannot tell apart from its own; remove " + dir + " or choose another --out";
    const std::string old = read_text(file.string());
    if (old != fp)
      return dir + " holds finished cases of a study made by another build of lpesim or from other inputs (" +
             file.string() + ": " + first_difference(old, fp) + "); a study resumes only with the same program "
             "and inputs: remove " + dir + " or choose another --out";
    return "";
  }
  fs::create_directories(dir);
  write_file_atomically(file.string(), fp);
  return "";
}

}  // namespace lpesim::experiments
