// write_g9, history.csv's numbers: the characters of std::to_chars(general, 9), "%.9g", on
// every kind of double (random bits, every decimal exponent, powers of ten and their
// neighbours, ties at the ninth digit, the range's ends, zeros, non-finite), and the committed
// reference history written again, byte for byte.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/history.hpp"
#include "experiments/number_text.hpp"
#include "tests/engine_fixture.hpp"

using lpesim::experiments::write_g9;

namespace {

std::string exact(double v) {
  char buf[64];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9).ptr);
}
std::string fast(double v) {
  char buf[64];
  return std::string(buf, write_g9(buf, buf + sizeof buf, v));
}

// How many of vs write_g9 writes otherwise than std::to_chars; the first in *first.
int mismatches(const std::vector<double>& vs, std::string* first) {
  int bad = 0;
  for (double v : vs)
    if (fast(v) != exact(v)) {
      if (!bad) *first = exact(v) + " written as " + fast(v);
      ++bad;
    }
  return bad;
}

}  // namespace

TEST(WriteG9, WritesWhatToCharsWritesOnRandomBitsAndEveryExponent) {
  std::mt19937_64 rng(12345);
  std::vector<double> vs;
  for (int i = 0; i < 200000; ++i) {  // random bit patterns: every exponent, NaNs, infinities
    const uint64_t bits = rng();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    vs.push_back(v);
  }
  std::uniform_real_distribution<double> e(-40.0, 40.0), m(1.0, 10.0);
  for (int i = 0; i < 400000; ++i) vs.push_back((i % 2 ? -1 : 1) * m(rng) * std::pow(10.0, std::floor(e(rng))));
  std::string first;
  EXPECT_EQ(mismatches(vs, &first), 0) << first;
}

TEST(WriteG9, WritesWhatToCharsWritesAtPowersOfTenTiesAndEnds) {
  std::vector<double> vs = {0.0, -0.0, std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                            std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::denorm_min(),
                            std::numeric_limits<double>::max(), std::numeric_limits<double>::min(), 1.0, -1.0, 0.1,
                            0.5e-4, 0.99999999949e-4, 1e-5, 123456789.5, 100000000.5, 999999999.5, 999999999.4999,
                            0.00012345678949999, 1.5, 2.5, 1e9, 1e8, 999999999, 99999999.95, 5e-324};
  for (int x = -40; x <= 40; ++x) {
    const double p = std::pow(10.0, x);
    for (double q : {p, std::nextafter(p, 0.0), std::nextafter(p, 1e300), p * (1 - 5e-10), p * (1 + 5e-10),
                     p * 1.000000005, p * 9.999999995, p * 9.9999999949, p * 9.99999999951})
      vs.push_back(q);
  }
  for (int i = 0; i < 100000; ++i) vs.push_back(i * 0.5 + 0.25);  // exact halves and quarters
  for (int i = 0; i < 100000; ++i) vs.push_back(123456789.0 + i * 0.5);  // ties at the ninth digit
  std::string first;
  EXPECT_EQ(mismatches(vs, &first), 0) << first;
}

TEST(WriteG9, TheReferenceHistoryIsWrittenAgainByteForByte) {
  const std::string path = lpesim::testing::source_path("results/reference/history.csv");
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  lpesim::experiments::History h;
  std::istringstream lines(text);
  std::string line;
  ASSERT_TRUE(std::getline(lines, line));
  for (size_t a = 0; a <= line.size();) {
    const size_t b = std::min(line.find(',', a), line.size());
    h.columns.push_back(line.substr(a, b - a));
    a = b + 1;
  }
  while (std::getline(lines, line)) {
    for (size_t a = 0; a < line.size();) {
      const size_t b = std::min(line.find(',', a), line.size());
      h.data.push_back(std::stod(line.substr(a, b - a)));
      a = b + 1;
    }
  }
  ASSERT_GT(h.rows(), 1000);
  const std::string out = ::testing::TempDir() + "/history_again.csv";
  h.write_csv(out);
  std::ifstream again(out);
  std::stringstream ss2;
  ss2 << again.rdbuf();
  EXPECT_TRUE(ss2.str() == text) << "the rewritten history differs";
}
