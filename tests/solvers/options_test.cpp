// Each back end's options declared once (solvers/options.hpp): every declared default is an
// allowed value of its own declaration, and check_options (what `lpesim run` calls before a
// run starts) refuses a bad value with a message naming the back end, the key, the value and
// what is allowed — the same verdict as the back end's own reading of the value.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "solvers/registry.hpp"

namespace lpesim::solvers::testing {
namespace {

std::string refusal(const std::string& solver, const std::string& key, const std::string& value) {
  OptionMap o;
  o.set(key, value);
  try {
    check_options(*find_backend(solver), o);
  } catch (const OptionError& e) {
    return e.what();
  }
  return "";
}

void expect_refused(const std::string& solver, const std::string& key, const std::string& value,
                    const std::string& allowed_words) {
  const std::string e = refusal(solver, key, value);
  ASSERT_FALSE(e.empty()) << solver << " " << key << "=" << value << " was accepted";
  EXPECT_NE(e.find("'" + solver + "'"), std::string::npos) << e;
  EXPECT_NE(e.find("'" + key + "'"), std::string::npos) << e;
  EXPECT_NE(e.find("'" + value + "'"), std::string::npos) << e;
  EXPECT_NE(e.find(allowed_words), std::string::npos) << e;
}

TEST(Options, EveryDeclaredDefaultIsAllowedByItsDeclaration) {
  int typed = 0;
  for (const BackendInfo& b : backends())
    for (const OptionDoc& d : b.options) {
      EXPECT_EQ(d.problem(d.default_value), "") << b.name << " " << d.key << "=" << d.default_value;
      OptionMap o;
      o.set(d.key, d.default_value);
      EXPECT_NO_THROW(check_options(b, o)) << b.name << " " << d.key;
      if (d.type != OptionType::Text) {
        ++typed;
      } else {
        EXPECT_TRUE(b.name == "nested" && d.key == "tears") << b.name << " " << d.key << " is not typed";
      }
    }
  EXPECT_GE(typed, 90);  // every option of every back end is typed
}

TEST(Options, ABadValueNamesBackEndKeyValueAndWhatIsAllowed) {
  expect_refused("newton", "tolerance", "-1", "a number > 0");
  expect_refused("newton", "tolerance", "abc", "a number > 0");
  expect_refused("broyden", "max_updates", "0", "an integer >= 1");
  expect_refused("newton", "line_search", "wolfe", "one of natural, armijo, nonmonotone, none");
  expect_refused("newton", "armijo", "1", "in (0, 1)");
  expect_refused("ida", "max_order", "6", "an integer in 1..5");
  expect_refused("ida", "linear_solver", "lapack", "one of klu, dense");
  expect_refused("kinsol-anderson", "damping", "1.5", "in (0, 1]");
  expect_refused("minpack-hybrj", "mode", "3", "an integer in 1..2");
  expect_refused("ceres-lm", "linear_solver", "magic", "one of dense_normal_cholesky");
  expect_refused("ptc", "dtau0", "0", "or auto");
  expect_refused("nlopt-sbplx", "initial_step", "nan", "a number > 0");
  expect_refused("nested", "order", "random", "one of auto, given");
  expect_refused("nested", "max_iterations", "0", "an integer >= 1");
  // Values against each other: the back end's own check, named the same way.
  OptionMap o;
  o.set("initial_step", "0.5");
  o.set("min_step", "0.6");
  try {
    check_options(*find_backend("homotopy"), o);
    FAIL() << "min_step above initial_step accepted";
  } catch (const OptionError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("'homotopy'"), std::string::npos) << w;
    EXPECT_NE(w.find("'min_step' = '0.6': must not exceed initial_step (0.5)"), std::string::npos) << w;
  }
}

TEST(Options, AllowedForms) {
  for (const char* v : {"true", "1", "yes", "on", "false", "0", "no", "off", "armijo", "none"})
    EXPECT_EQ(refusal("newton", "line_search", v), "") << v;  // the old booleans still read
  EXPECT_EQ(refusal("ptc", "dtau0", "auto"), "");
  EXPECT_EQ(refusal("ptc", "dtau_max", "inf"), "");
  EXPECT_NE(refusal("ptc", "dtau_increment", "inf"), "");  // a factor must be finite
  EXPECT_EQ(refusal("ceres-lm", "linear_solver", "DENSE_QR"), "");  // Ceres' names, either case
  EXPECT_EQ(refusal("ida", "max_order", "1"), "");
  EXPECT_NE(refusal("ida", "max_steps", "1.5"), "");
  EXPECT_NE(refusal("newton", "max_iterations", "99999999999"), "");  // beyond int
}

// The old booleans of line_search mean what they meant: true = armijo, false = none; the
// solver made from them does exactly the work of the one made from the words.
TEST(Options, AliasesReadAsTheChoiceTheyMean) {
  const BackendInfo& b = *find_backend("newton");
  const std::vector<OptionDoc>& docs = b.options;
  OptionMap old_true, armijo;
  old_true.set("line_search", "true");
  armijo.set("line_search", "armijo");
  EXPECT_EQ(OptionValues("newton", docs, old_true).text("line_search"), "armijo");
  EXPECT_EQ(OptionValues("newton", docs, armijo).text("line_search"), "armijo");
  OptionMap old_false;
  old_false.set("line_search", "off");
  EXPECT_EQ(OptionValues("newton", docs, old_false).text("line_search"), "none");
  EXPECT_DOUBLE_EQ(OptionValues("newton", docs, OptionMap{}).real("tolerance"), 1e-8);
  EXPECT_THROW((void)OptionValues("newton", docs, OptionMap{}).real("no_such_key"), std::logic_error);
}

}  // namespace
}  // namespace lpesim::solvers::testing
