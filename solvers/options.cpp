#include "solvers/options.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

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

// ---- declarations ------------------------------------------------------------------------------
namespace {

bool parse_bool(const std::string& s, bool& v) {
  if (s == "true" || s == "1" || s == "yes" || s == "on") return v = true, true;
  if (s == "false" || s == "0" || s == "no" || s == "off") return v = false, true;
  return false;
}

bool parse_real(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && end != s.c_str() && *end == '\0';
}

bool parse_integer(const std::string& s, long& v) {
  char* end = nullptr;
  errno = 0;
  v = std::strtol(s.c_str(), &end, 10);
  return !s.empty() && end != s.c_str() && *end == '\0' && errno == 0 &&
         v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max();
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string short_num(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

bool in_range(const OptionRange& r, double v) {
  if (std::isnan(v)) return false;
  if (r.lo_open ? !(v > r.lo) : !(v >= r.lo)) return false;
  if (r.hi_open ? !(v < r.hi) : !(v <= r.hi)) return false;
  return true;
}

std::string range_words(const OptionRange& r, bool integer) {
  const double inf = std::numeric_limits<double>::infinity();
  const bool has_lo = r.lo > -inf, has_hi = r.hi < inf || !r.hi_open;
  if (integer && has_lo && has_hi) return "in " + short_num(r.lo) + ".." + short_num(r.hi);
  if (has_lo && has_hi)
    return std::string("in ") + (r.lo_open ? "(" : "[") + short_num(r.lo) + ", " + short_num(r.hi) + (r.hi_open ? ")" : "]");
  if (has_lo) return (r.lo_open ? "> " : ">= ") + short_num(r.lo);
  if (has_hi) return (r.hi_open ? "< " : "<= ") + short_num(r.hi);
  return "";
}

std::string list_words(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}

}  // namespace

std::string OptionDoc::allowed() const {
  switch (type) {
    case OptionType::Text: return "text";
    case OptionType::Boolean: return "true or false";
    case OptionType::Choice: {
      std::string s = "one of " + list_words(choices);
      if (!aliases.empty()) {
        std::string a;
        for (auto& [from, to] : aliases) a += (a.empty() ? "" : ", ") + from + " = " + to;
        s += " (also " + a + ")";
      }
      return s;
    }
    case OptionType::Integer: {
      const std::string r = range_words(range, true);
      return r.empty() ? "an integer" : "an integer " + r;
    }
    case OptionType::Real: {
      std::string r = range_words(range, false);
      std::string s = r.empty() ? "a number" : "a number " + r;
      if (!range.hi_open && std::isinf(range.hi)) s += " (inf allowed)";
      for (auto& w : words) s += " or " + w;
      return s;
    }
  }
  return "";
}

std::string OptionDoc::problem(const std::string& t) const {
  switch (type) {
    case OptionType::Text: return "";
    case OptionType::Boolean: {
      bool b;
      return parse_bool(t, b) ? "" : "not a boolean";
    }
    case OptionType::Choice: {
      const std::string c = ignore_case ? lower(t) : t;
      for (auto& ch : choices)
        if ((ignore_case ? lower(ch) : ch) == c) return "";
      if (aliases.count(t)) return "";
      return "not an allowed value";
    }
    case OptionType::Integer: {
      long v;
      if (!parse_integer(t, v)) return "not an integer";
      return in_range(range, static_cast<double>(v)) ? "" : "out of range";
    }
    case OptionType::Real: {
      for (auto& w : words)
        if (t == w) return "";
      double v;
      if (!parse_real(t, v)) return "not a number";
      // Finite unless the range allows +inf itself (a cap that may be lifted: dtau_max = inf).
      if (!std::isfinite(v) && !(v > 0 && std::isinf(range.hi) && !range.hi_open)) return "not a finite number";
      return in_range(range, v) ? "" : "out of range";
    }
  }
  return "";
}

namespace {
OptionDoc declared(std::string key, std::string def, std::string help, OptionType type) {
  OptionDoc d;
  d.key = std::move(key);
  d.default_value = std::move(def);
  d.help = std::move(help);
  d.type = type;
  return d;
}
}  // namespace

OptionDoc real_option(std::string key, std::string def, OptionRange range, std::string help) {
  OptionDoc d = declared(std::move(key), std::move(def), std::move(help), OptionType::Real);
  d.range = range;
  return d;
}
OptionDoc integer_option(std::string key, std::string def, OptionRange range, std::string help) {
  OptionDoc d = declared(std::move(key), std::move(def), std::move(help), OptionType::Integer);
  d.range = range;
  return d;
}
OptionDoc bool_option(std::string key, std::string def, std::string help) {
  OptionDoc d = declared(std::move(key), std::move(def), std::move(help), OptionType::Boolean);
  return d;
}
OptionDoc choice_option(std::string key, std::string def, std::vector<std::string> choices, std::string help) {
  OptionDoc d = declared(std::move(key), std::move(def), std::move(help), OptionType::Choice);
  d.choices = std::move(choices);
  return d;
}
OptionDoc text_option(std::string key, std::string def, std::string help) {
  return declared(std::move(key), std::move(def), std::move(help), OptionType::Text);
}

namespace {
OptionError value_error(const std::string& solver, const OptionDoc& d, const std::string& value, const std::string& why) {
  return OptionError("solver '" + solver + "': option '" + d.key + "' = '" + value + "': " + why + "; must be " +
                     d.allowed() + " (default " + (d.default_value.empty() ? "empty" : d.default_value) + ")");
}
}  // namespace

void validate_options(const std::string& solver, const std::vector<OptionDoc>& docs, const OptionMap& o) {
  o.check_known(solver, docs);
  for (auto& d : docs) {
    auto it = o.values().find(d.key);
    if (it == o.values().end()) continue;
    if (std::string why = d.problem(it->second); !why.empty()) throw value_error(solver, d, it->second, why);
  }
}

OptionValues::OptionValues(std::string solver, const std::vector<OptionDoc>& docs, const OptionMap& o)
    : solver_(std::move(solver)), docs_(docs), o_(o) {
  validate_options(solver_, docs_, o_);
}

const OptionDoc& OptionValues::doc(const std::string& k, OptionType t) const {
  for (auto& d : docs_)
    if (d.key == k) {
      if (d.type != t) throw std::logic_error(solver_ + ": option '" + k + "' read as another type than declared");
      return d;
    }
  throw std::logic_error(solver_ + ": option '" + k + "' read but not declared");
}

std::string OptionValues::raw(const OptionDoc& d) const {
  auto it = o_.values().find(d.key);
  return it == o_.values().end() ? d.default_value : it->second;
}

double OptionValues::real(const std::string& k) const {
  double v = 0;
  const std::string t = raw(doc(k, OptionType::Real));
  if (!parse_real(t, v)) throw std::logic_error(solver_ + ": option '" + k + "' has no numeric value ('" + t + "')");
  return v;
}
int OptionValues::integer(const std::string& k) const {
  long v = 0;
  const std::string t = raw(doc(k, OptionType::Integer));
  if (!parse_integer(t, v)) throw std::logic_error(solver_ + ": option '" + k + "' has no integer value ('" + t + "')");
  return static_cast<int>(v);
}
bool OptionValues::flag(const std::string& k) const {
  bool v = false;
  const std::string t = raw(doc(k, OptionType::Boolean));
  if (!parse_bool(t, v)) throw std::logic_error(solver_ + ": option '" + k + "' has no boolean value ('" + t + "')");
  return v;
}
std::string OptionValues::text(const std::string& k) const {
  for (auto& d : docs_)
    if (d.key == k) {
      if (d.type != OptionType::Choice && d.type != OptionType::Text && d.type != OptionType::Real)
        throw std::logic_error(solver_ + ": option '" + k + "' read as text");
      const std::string t = raw(d);
      if (auto a = d.aliases.find(t); a != d.aliases.end()) return a->second;
      return t;
    }
  throw std::logic_error(solver_ + ": option '" + k + "' read but not declared");
}

OptionError OptionValues::error(const std::string& k, const std::string& why) const {
  // The value is allowed by its declaration; why says what it must be with the others.
  for (auto& d : docs_)
    if (d.key == k) return OptionError("solver '" + solver_ + "': option '" + k + "' = '" + raw(d) + "': " + why);
  throw std::logic_error(solver_ + ": option '" + k + "' not declared");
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
