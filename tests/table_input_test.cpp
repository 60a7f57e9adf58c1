// The combustion table's reader (model::CombustionTable::load) rejects a malformed table with
// its file and line: every row has the header's number of fields (a row one field short was
// read as if it were whole), every field is a whole, finite number.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "model/combustion_table.hpp"
#include "tests/csv_rows.hpp"
#include "tests/engine_fixture.hpp"

using lpesim::model::CombustionTable;

namespace {

const char* kHeader7 = "p_Pa,of,T_K,cstar_m_s,gamma_s,R_J_kgK,M_kg_kmol\n";

// Writes text to a file of its own in the temporary directory and returns the path.
std::string table_file(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / ("lpesim_table_input_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string p = (dir / (name + ".csv")).string();
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// The message of the error load throws, or "" if it loads.
std::string load_error(const std::string& path) {
  try {
    CombustionTable::load(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

const std::string kRows7 =
    "1e5,1,1000,1200,1.2,300,20\n"
    "1e5,2,2000,1500,1.2,320,21\n"
    "1e6,1,1100,1250,1.21,300,20\n"
    "1e6,2,2100,1550,1.19,310,21\n";

}  // namespace

TEST(CombustionTableInput, AWholeTableLoads) {
  const std::string p = table_file("whole", std::string("# comment\n") + kHeader7 + kRows7);
  EXPECT_EQ(load_error(p), "");
  const auto t = CombustionTable::load(p);
  EXPECT_EQ(t.pressures().size(), 2u);
  EXPECT_EQ(t.mixture_ratios().size(), 2u);
  EXPECT_DOUBLE_EQ(t.at(1e5, 2).T_K, 2000.0);
  // Six columns (no molar mass) is a whole table too, and so is the shipped one.
  EXPECT_EQ(load_error(table_file("six", "p_Pa,of,T_K,cstar_m_s,gamma_s,R_J_kgK\n"
                                         "1e5,1,1000,1200,1.2,300\n1e5,2,2000,1500,1.2,320\n"
                                         "1e6,1,1100,1250,1.21,300\n1e6,2,2100,1550,1.19,310\n")),
            "");
  EXPECT_EQ(load_error(lpesim::testing::source_path("model/data/rp1_irfna.csv")), "");
}

TEST(CombustionTableInput, ARowOneFieldShortIsRejectedWithFileAndLine) {
  // Line 4 (after the comment and the header) lacks its molar mass: 6 of the header's 7.
  const std::string p = table_file("short", std::string("# comment\n") + kHeader7 +
                                                "1e5,1,1000,1200,1.2,300,20\n"
                                                "1e5,2,2000,1500,1.2,320\n"
                                                "1e6,1,1100,1250,1.21,300,20\n"
                                                "1e6,2,2100,1550,1.19,310,21\n");
  EXPECT_EQ(load_error(p), p + ":4: row has 6 fields, expected 7 as in the header");
  // With a six-column header, a five-field row (R missing) is short too.
  const std::string q = table_file("short6", "p_Pa,of,T_K,cstar_m_s,gamma_s,R_J_kgK\n"
                                             "1e5,1,1000,1200,1.2,300\n1e5,2,2000,1500,1.2\n");
  EXPECT_EQ(load_error(q), q + ":3: row has 5 fields, expected 6 as in the header");
  // A trailing comma is an empty field: the count is right, the field is not a number.
  const std::string r = table_file("trailing", std::string(kHeader7) + "1e5,1,1000,1200,1.2,300,\n");
  EXPECT_EQ(load_error(r), r + ":2: not a number: ''");
}

TEST(CombustionTableInput, ARowOneFieldLongAndBadNumbersAreRejected) {
  const std::string p = table_file("long", std::string(kHeader7) + "1e5,1,1000,1200,1.2,300,20,7\n");
  EXPECT_EQ(load_error(p), p + ":2: row has 8 fields, expected 7 as in the header");
  const std::string q = table_file("garbage", std::string(kHeader7) + "1e5,1,1000x,1200,1.2,300,20\n");
  EXPECT_EQ(load_error(q), q + ":2: not a number: '1000x'");
  const std::string n = table_file("nan", std::string(kHeader7) + "nan,1,1000,1200,1.2,300,20\n");
  EXPECT_EQ(load_error(n), n + ":2: not a number: 'nan'");
  const std::string h = table_file("header", "p_Pa,of,T_K\n1e5,1,1000\n");
  EXPECT_EQ(load_error(h), h + ":1: header has 3 columns, expected at least 6 (p_Pa,of,T_K,cstar_m_s,gamma_s,R_J_kgK)");
  // CRLF line ends are whole lines, not a field with a carriage return.
  std::string crlf = std::string(kHeader7) + kRows7;
  for (size_t i = crlf.find('\n'); i != std::string::npos; i = crlf.find('\n', i + 2)) crlf.insert(i, "\r");
  EXPECT_EQ(load_error(table_file("crlf", crlf)), "");
}

TEST(CombustionTableInput, TheShippedTableReadsAsStrtodReadsIt) {
  // load parses with std::from_chars; strtod (what std::stod called) rounds correctly too, so
  // every grid value must be the same double. At a grid point below the last pressure and the
  // last O/F the interpolation weights are exactly 0, which returns the stored value itself.
  const std::string path = lpesim::testing::source_path("model/data/rp1_irfna.csv");
  const auto t = CombustionTable::load(path);
  const auto rows = lpesim::testing::csv_rows(path);
  for (const auto& row : rows) {
    auto num = [&](const char* column) { return std::strtod(row.at(column).c_str(), nullptr); };
    const double p = num("p_Pa"), of = num("of");
    if (p == t.pressures().back() || of == t.mixture_ratios().back()) continue;
    const auto g = t.at(p, of);
    EXPECT_EQ(g.T_K, num("T_K")) << p << " " << of;
    EXPECT_EQ(g.cstar_m_s, num("cstar_m_s")) << p << " " << of;
    EXPECT_EQ(g.gamma, num("gamma_s")) << p << " " << of;
    EXPECT_EQ(g.R_J_kgK, num("R_J_kgK")) << p << " " << of;
  }
  EXPECT_EQ(rows.size(), t.pressures().size() * t.mixture_ratios().size());
}

TEST(CombustionTableInput, SpacesAndSignsAroundANumberAreTaken) {
  const std::string p = table_file("spaces", std::string(kHeader7) +
                                                 " 1e5,+1, 1000 ,1200,1.2,300,20\n"
                                                 "1e5,2,2000,1500,1.2,320,21\n"
                                                 "1e6,1,1100,1250,1.21,300,20\n"
                                                 "1e6,2,2100,1550,1.19,310,21\n"
                                                 "1e6,2,2200,1550,1.19,310,21\n");  // again: the last row counts
  EXPECT_EQ(load_error(p), "");
  const auto t = CombustionTable::load(p);
  EXPECT_EQ(t.at(1e5, 1).T_K, 1000.0);
  EXPECT_EQ(t.at(1e6, 2).T_K, 2200.0);
  const std::string q = table_file("plusminus", std::string(kHeader7) + "1e5,+-1,1000,1200,1.2,300,20\n");
  EXPECT_EQ(load_error(q), q + ":2: not a number: '+-1'");
}
