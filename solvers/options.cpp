#include "solvers/options.hpp"

#include <cmath>
#include <cstdlib>

namespace lpesim::solvers {

void OptionMap::check_known(const std::string& solver, const std::vector<OptionDoc>& docs) const {
  for (auto& [k, v] : kv_) {
    bool ok = false;
    for (auto& d : docs) ok = ok || d.key == k;
    if (!ok) {
      std::string known;
      for (auto& d : docs) known += (known.empty() ? "" : ", ") + d.key;
      throw OptionError("solver '" + solver + "' has no option '" + k + "' (options: " + known + ")");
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
