#include "model/combustion_table.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string_view>
#include <vector>

namespace lpesim::model {

void CombustionTable::Grid::index() {
  const int bins = 4096;
  x0 = g.front();
  inv_bin = bins / (g.back() - g.front());
  bin_cell.resize(bins + 1);
  int i = 0;
  for (int b = 0; b <= bins; ++b) {
    double xb = x0 + b / inv_bin;
    while (i + 2 < static_cast<int>(g.size()) && g[i + 1] <= xb) ++i;
    bin_cell[b] = i;
  }
}

CombustionTable CombustionTable::load(const std::string& path) {
  // The whole file at once, read by lines and fields in place, numbers by std::from_chars
  // (correctly rounded, as strtod is, so the same doubles; locale-free). Every lpesim process
  // loads the table: through getline, substr and std::stod it was some 7 million instructions,
  // about 1 % of a nested start-up's.
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open combustion table");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  struct Row {
    double p, of;
    std::array<double, 4> v;
  };
  std::vector<Row> rows;
  int lineno = 0;
  size_t ncols = 0;  // the header's: every row must have as many fields
  auto where = [&] { return path + ":" + std::to_string(lineno) + ": "; };
  std::vector<std::string_view> cells;
  std::vector<double> v;
  for (size_t b = 0; b < text.size();) {
    size_t e = text.find('\n', b);
    if (e == std::string::npos) e = text.size();
    std::string_view line(text.data() + b, e - b);
    b = e + 1;
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);  // CRLF files
    if (line.empty() || line[0] == '#') continue;
    // Fields split at commas; a trailing comma ends an empty last field (counted).
    cells.clear();
    for (size_t f = 0;;) {
      const size_t c = line.find(',', f);
      cells.push_back(line.substr(f, c == std::string_view::npos ? std::string_view::npos : c - f));
      if (c == std::string_view::npos) break;
      f = c + 1;
    }
    if (ncols == 0) {  // column names
      ncols = cells.size();
      if (ncols < 6)
        throw std::runtime_error(where() + "header has " + std::to_string(ncols) +
                                 " columns, expected at least 6 (p_Pa,of,T_K,cstar_m_s,gamma_s,R_J_kgK)");
      continue;
    }
    if (cells.size() != ncols)
      throw std::runtime_error(where() + "row has " + std::to_string(cells.size()) + " fields, expected " +
                               std::to_string(ncols) + " as in the header");
    v.clear();
    for (std::string_view cell : cells) {
      // A decimal number, spaces or tabs around it, a sign before it (as std::stod took them).
      const char* first = cell.data();
      const char* last = cell.data() + cell.size();
      while (first < last && (*first == ' ' || *first == '\t')) ++first;
      if (first + 1 < last && *first == '+' && first[1] != '-') ++first;
      double x = 0;
      const auto [ptr, ec] = std::from_chars(first, last, x);
      const char* end = ec == std::errc() ? ptr : cell.data();
      while (end < last && (*end == ' ' || *end == '\t')) ++end;
      if (ec != std::errc() || end != last || !std::isfinite(x))
        throw std::runtime_error(where() + "not a number: '" + std::string(cell) + "'");
      v.push_back(x);
    }
    if (v[2] <= 0 || v[3] <= 0 || v[4] <= 1.0 || v[5] <= 0)
      throw std::runtime_error(where() + "non-physical T, c*, gamma or R");
    rows.push_back({v[0], v[1], {v[2], v[3], v[4], v[5]}});
  }
  // By (p, O/F); a point given twice keeps its last row.
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.p != b.p ? a.p < b.p : a.of < b.of; });
  size_t kept = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (kept > 0 && rows[kept - 1].p == rows[i].p && rows[kept - 1].of == rows[i].of) rows[kept - 1] = rows[i];
    else rows[kept++] = rows[i];
  }
  rows.resize(kept);
  CombustionTable t;
  for (const Row& r : rows) { t.p_.push_back(r.p); t.of_.push_back(r.of); }
  auto uniq = [](std::vector<double>& g) { std::sort(g.begin(), g.end()); g.erase(std::unique(g.begin(), g.end()), g.end()); };
  uniq(t.p_); uniq(t.of_);
  if (t.p_.size() < 2 || t.of_.size() < 2 || rows.size() != t.p_.size() * t.of_.size())
    throw std::runtime_error(path + ": table is not a full rectangular grid in (p, O/F)");
  t.pg_.g = t.p_;
  t.og_.g = t.of_;
  t.pg_.index();
  t.og_.index();
  // rows is the full grid in (p, O/F) order now (the count above): p-major, as the lookups read it.
  for (const Row& r : rows) t.val_.insert(t.val_.end(), r.v.begin(), r.v.end());
  return t;
}

}  // namespace lpesim::model
