#pragma once
// Options of a back end: a documented list of (key, default, meaning); values come from the
// command line (--solver-option key=value) or the input file ([solver.NAME] table).
// Unknown keys and malformed values are errors that name the key.
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace lpesim::solvers {

struct OptionDoc {
  std::string key, default_value, help;
};

class OptionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class OptionMap {
 public:
  OptionMap() = default;
  explicit OptionMap(std::map<std::string, std::string> kv) : kv_(std::move(kv)) {}
  void set(const std::string& k, const std::string& v) { kv_[k] = v; }
  // Throws OptionError if a key is not among the documented ones.
  void check_known(const std::string& solver, const std::vector<OptionDoc>& docs) const;
  double get_double(const std::string& k, double def) const;
  int get_int(const std::string& k, int def) const;
  bool get_bool(const std::string& k, bool def) const;
  std::string get_string(const std::string& k, const std::string& def) const;
  const std::map<std::string, std::string>& values() const { return kv_; }

 private:
  std::map<std::string, std::string> kv_;
};

// Readers for values an algorithm cannot do without: each throws OptionError naming the key.
double positive_option(const OptionMap& o, const std::string& k, double def);     // > 0, finite
double nonnegative_option(const OptionMap& o, const std::string& k, double def);  // >= 0, finite
double fraction_option(const OptionMap& o, const std::string& k, double def);     // in (0, 1)
int count_option(const OptionMap& o, const std::string& k, int def, int min);      // >= min

}  // namespace lpesim::solvers
