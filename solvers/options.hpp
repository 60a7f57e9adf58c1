#pragma once
// Options of a back end, each declared once (after ceres::Solver::Options and its IsValid): key,
// type, default, meaning and what values are allowed, in one OptionDoc. From that declaration
// come the `lpesim solvers` listing (key, default, allowed(), help), the check before a run
// starts (validate_options: unknown keys and every given value, with a message naming the back
// end, the key, the value and what is allowed) and the reading of values (OptionValues: the
// given value, or the declared default). Values come from the command line
// (--solver-option key=value) or the input file ([solver.NAME] table).
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace lpesim::solvers {

enum class OptionType {
  Text,     // any string; not checked (an option whose reader checks it itself)
  Real,     // a number (strtod: "inf" too) within range
  Integer,  // a decimal integer within range
  Boolean,  // true/false, 1/0, yes/no, on/off
  Choice,   // one of choices (or of the words of aliases, which mean one of the choices)
};

// The allowed interval of a Real or Integer option: lo and hi, each closed unless *_open.
// Real options are finite unless hi = +inf is closed (then "inf" is allowed).
struct OptionRange {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
};
inline OptionRange positive() { return {0.0, std::numeric_limits<double>::infinity(), true, true}; }
inline OptionRange nonnegative() { return {0.0, std::numeric_limits<double>::infinity(), false, true}; }
inline OptionRange fraction() { return {0.0, 1.0, true, true}; }  // (0, 1)
inline OptionRange at_least(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, true}; }
inline OptionRange between(double lo, double hi) { return {lo, hi, false, false}; }  // [lo, hi]

struct OptionDoc {
  std::string key, default_value, help;
  OptionType type = OptionType::Text;
  OptionRange range;                                 // Real, Integer
  std::vector<std::string> choices;                  // Choice
  std::map<std::string, std::string> aliases;        // Choice: an older word -> the choice it means
  std::vector<std::string> words;                    // Real: words allowed besides numbers ("auto")
  bool ignore_case = false;                          // Choice: compared without case (a library's names)

  // What values are allowed, for messages and the listing: "a number > 0", "an integer in 1..5",
  // "one of klu, dense", "true or false".
  std::string allowed() const;
  // Why text is not an allowed value of this option, or "" if it is.
  std::string problem(const std::string& text) const;
};

// Declarations (the default is written as the listing shows it and as a user would type it).
OptionDoc real_option(std::string key, std::string def, OptionRange range, std::string help);
OptionDoc integer_option(std::string key, std::string def, OptionRange range, std::string help);
OptionDoc bool_option(std::string key, std::string def, std::string help);
OptionDoc choice_option(std::string key, std::string def, std::vector<std::string> choices, std::string help);
OptionDoc text_option(std::string key, std::string def, std::string help);

class OptionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class OptionMap {
 public:
  OptionMap() = default;
  explicit OptionMap(std::map<std::string, std::string> kv) : kv_(std::move(kv)) {}
  void set(const std::string& k, const std::string& v) { kv_[k] = v; }
  // Throws OptionError if a key is not among the documented ones (naming the nearest).
  void check_known(const std::string& solver, const std::vector<OptionDoc>& docs) const;
  double get_double(const std::string& k, double def) const;
  int get_int(const std::string& k, int def) const;
  bool get_bool(const std::string& k, bool def) const;
  std::string get_string(const std::string& k, const std::string& def) const;
  const std::map<std::string, std::string>& values() const { return kv_; }
  bool has(const std::string& k) const { return kv_.count(k) != 0; }

 private:
  std::map<std::string, std::string> kv_;
};

// Checks every key of o against the declarations of back end `solver` and every value against
// its declaration. Throws OptionError: "solver 'newton': option 'tolerance' = '-1': must be a
// number > 0 (default 1e-8)".
void validate_options(const std::string& solver, const std::vector<OptionDoc>& docs, const OptionMap& o);

// The values of a back end's options, validated on construction (validate_options), each the
// given value or its declared default. Asking for an undeclared key, or for a type other than
// the declared one, is a programming error (std::logic_error).
class OptionValues {
 public:
  OptionValues(std::string solver, const std::vector<OptionDoc>& docs, const OptionMap& o);
  double real(const std::string& k) const;
  int integer(const std::string& k) const;
  bool flag(const std::string& k) const;
  // A Choice's value with an alias replaced by the choice it means; a Text's value as given.
  std::string text(const std::string& k) const;
  bool given(const std::string& k) const { return o_.has(k); }
  // An OptionError for a value allowed by its declaration but not with the others (min_step
  // above initial_step): "solver 'homotopy': option 'min_step' = '0.5': " + why, where why
  // says what the value must be ("must not exceed initial_step (0.1)").
  OptionError error(const std::string& k, const std::string& why) const;

 private:
  const OptionDoc& doc(const std::string& k, OptionType t) const;
  std::string raw(const OptionDoc& d) const;
  std::string solver_;
  const std::vector<OptionDoc>& docs_;
  const OptionMap& o_;
};

// Readers for options declared without a type (OptionType::Text: the nested back end's, which
// reads and checks its own): each throws OptionError naming the key.
double positive_option(const OptionMap& o, const std::string& k, double def);     // > 0, finite
double nonnegative_option(const OptionMap& o, const std::string& k, double def);  // >= 0, finite
double fraction_option(const OptionMap& o, const std::string& k, double def);     // in (0, 1)
int count_option(const OptionMap& o, const std::string& k, int def, int min);      // >= min

}  // namespace lpesim::solvers
