#include "solvers/options.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace lpesim::solvers {
namespace {

// Levenshtein distance: insertions, deletions and substitutions that turn a into b.
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

void OptionMap::check_known(const std::string& solver, const std::vector<OptionDoc>& docs) const {
  for (auto& [k, v] : kv_) {
    bool ok = false;
    for (auto& d : docs) ok = ok || d.key == k;
    if (!ok) {
      std::string known, nearest;
      size_t best = std::string::npos;
      for (auto& d : docs) {
        known += (known.empty() ? "" : ", ") + d.key;
        if (const size_t e = edit_distance(k, d.key); e < best) best = e, nearest = d.key;
      }
      // A near miss (a typo: at most a third of the name wrong) is named first.
      const std::string hint = !nearest.empty() && 3 * best <= std::max(k.size(), nearest.size())
                                   ? "; did you mean '" + nearest + "'?"
                                   : "";
      throw OptionError("solver '" + solver + "' has no option '" + k + "'" + hint + " (options: " + known + ")");
    }
  }
}

double OptionMap::get_double(const std::string& k, double def) const {
  auto it = kv_.find(k);
  if (it == kv_.end()) return def;
  char* end = nullptr;
  double v = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || *end != '\0') throw OptionError("option '" + k + "': not a number: '" + it->second + "'");
  return v;
}

int OptionMap::get_int(const std::string& k, int def) const {
  auto it = kv_.find(k);
  if (it == kv_.end()) return def;
  char* end = nullptr;
  long v = std::strtol(it->second.c_str(), &end, 10);
  if (end == it->second.c_str() || *end != '\0') throw OptionError("option '" + k + "': not an integer: '" + it->second + "'");
  return static_cast<int>(v);
}

bool OptionMap::get_bool(const std::string& k, bool def) const {
  auto it = kv_.find(k);
  if (it == kv_.end()) return def;
  const std::string& s = it->second;
  if (s == "true" || s == "1" || s == "yes" || s == "on") return true;
  if (s == "false" || s == "0" || s == "no" || s == "off") return false;
  throw OptionError("option '" + k + "': not a boolean: '" + s + "'");
}

std::string OptionMap::get_string(const std::string& k, const std::string& def) const {
  auto it = kv_.find(k);
  return it == kv_.end() ? def : it->second;
}

double positive_option(const OptionMap& o, const std::string& k, double def) {
  const double v = o.get_double(k, def);
  if (!(v > 0.0) || !std::isfinite(v)) throw OptionError("option '" + k + "': must be a positive number");
  return v;
}

double nonnegative_option(const OptionMap& o, const std::string& k, double def) {
  const double v = o.get_double(k, def);
  if (!(v >= 0.0) || !std::isfinite(v)) throw OptionError("option '" + k + "': must be a non-negative number");
  return v;
}

double fraction_option(const OptionMap& o, const std::string& k, double def) {
  const double v = o.get_double(k, def);
  if (!(v > 0.0 && v < 1.0)) throw OptionError("option '" + k + "': must be in (0, 1)");
  return v;
}

int count_option(const OptionMap& o, const std::string& k, int def, int min) {
  const int v = o.get_int(k, def);
  if (v < min) throw OptionError("option '" + k + "': must be an integer >= " + std::to_string(min));
  return v;
}

}  // namespace lpesim::solvers
