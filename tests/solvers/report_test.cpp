#include <gtest/gtest.h>

#include "solvers/options.hpp"
#include "solvers/report.hpp"

using namespace lpesim::solvers;

TEST(OptionMap, RejectsUnknownKeyAndBadNumber) {
  OptionMap m({{"max_iterations", "abc"}, {"bogus", "1"}});
  EXPECT_THROW(m.check_known("x", {{"max_iterations", "50", "cap"}}), OptionError);
  EXPECT_THROW(m.get_int("max_iterations", 5), OptionError);
  EXPECT_EQ(m.get_int("absent", 7), 7);
}
