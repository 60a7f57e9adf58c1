#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>

#include "solvers/options.hpp"
#include "solvers/registry.hpp"
#include "solvers/report.hpp"

using namespace lpesim::solvers;

TEST(OptionMap, RejectsUnknownKeyAndBadNumber) {
  OptionMap m({{"max_iterations", "abc"}, {"bogus", "1"}});
  EXPECT_THROW(m.check_known("x", {text_option("max_iterations", "50", "cap")}), OptionError);
  EXPECT_THROW(m.get_int("max_iterations", 5), OptionError);
  EXPECT_EQ(m.get_int("absent", 7), 7);
}

TEST(OptionMap, AnUnknownKeyNamesTheNearestKnownOne) {
  const std::vector<OptionDoc> docs{text_option("max_iterations", "50", "cap"), text_option("tolerance", "1e-8", "on |r|max")};
  try {
    OptionMap(std::map<std::string, std::string>{{"max_iteration", "3"}}).check_known("newton", docs);
    FAIL() << "no OptionError";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'max_iterations'?"), std::string::npos) << e.what();
  }
  try {  // nothing near: no guess, only the list
    OptionMap(std::map<std::string, std::string>{{"zzz", "3"}}).check_known("newton", docs);
    FAIL() << "no OptionError";
  } catch (const OptionError& e) {
    EXPECT_EQ(std::string(e.what()).find("did you mean"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("options: max_iterations, tolerance"), std::string::npos) << e.what();
  }
}

TEST(SolveReport, ConcludeKeepsTerminationAndConvergedTogether) {
  SolveReport r;
  r.converged = false;
  r.conclude(Termination::MaxIterations, "max_iterations (3) reached");
  EXPECT_EQ(r.termination, Termination::MaxIterations);
  EXPECT_EQ(r.brief().rfind("max_iterations: ", 0), 0u) << r.brief();
  r.converged = true;  // the returned point met the tolerance after all: that decides
  r.conclude(Termination::MaxIterations, "|r|max below tolerance");
  EXPECT_EQ(r.termination, Termination::Converged);
  EXPECT_NE(r.full().find("termination            converged"), std::string::npos) << r.full();
  EXPECT_EQ(r.full().find("events"), std::string::npos) << "no DAE lines for an algebraic solve";
  r.steps = 12;
  EXPECT_NE(r.full().find("steps                  12"), std::string::npos) << r.full();
}

TEST(SolveReport, EveryTerminationHasItsOwnName) {
  std::set<std::string> names;
  for (int t = 0; t <= static_cast<int>(Termination::LibraryError); ++t)
    names.insert(termination_name(static_cast<Termination>(t)));
  EXPECT_EQ(names.size(), static_cast<size_t>(Termination::LibraryError) + 1);
  EXPECT_EQ(names.count("unknown"), 0u);
}

// Each option's documented default is a value its back end accepts as it reads options (the
// documentation and the reader cannot drift apart unnoticed), and a wrong type is refused.
TEST(Registry, EveryDocumentedDefaultIsAcceptedByItsBackEnd) {
  for (const BackendInfo& b : backends()) {
    for (const OptionDoc& d : b.options) {
      OptionMap m(std::map<std::string, std::string>{{d.key, d.default_value}});
      EXPECT_NO_THROW(check_options(b, m)) << b.name << ": " << d.key << " = '" << d.default_value << "'";
    }
    OptionMap bad(std::map<std::string, std::string>{{"tolerance", "not-a-number"}});
    bool has_tolerance = false;
    for (const OptionDoc& d : b.options) has_tolerance = has_tolerance || d.key == "tolerance";
    if (has_tolerance) {
      EXPECT_THROW(check_options(b, bad), OptionError) << b.name;
    }
  }
}

TEST(SolveReport, ResetGivesTheDefaultsAndKeepsTheReasonsStorage) {
  SolveReport r;
  r.conclude(Termination::MaxIterations, "max_iterations (3) reached, with words enough for the heap");
  r.iterations = 3;
  r.residual_norm = 2.5;
  r.steps = 4;
  r.t_reached = 1.0;
  const char* storage = r.reason.data();
  r.reset();
  EXPECT_EQ(r.full(), SolveReport{}.full());
  EXPECT_FALSE(r.converged);
  EXPECT_TRUE(r.reason.empty());
  EXPECT_EQ(r.reason.data(), storage);
}
