#include "model/combustion_table.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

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
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open combustion table");
  std::map<std::pair<double, double>, std::array<double, 4>> rows;
  std::string line;
  int lineno = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    if (!header) { header = true; continue; }  // column names
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(ss, cell, ',')) {
      try { v.push_back(std::stod(cell)); } catch (...) {
        throw std::runtime_error(path + ":" + std::to_string(lineno) + ": not a number: '" + cell + "'");
      }
    }
    if (v.size() < 6)
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected at least 6 columns");
    if (v[2] <= 0 || v[3] <= 0 || v[4] <= 1.0 || v[5] <= 0)
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": non-physical T, c*, gamma or R");
    rows[{v[0], v[1]}] = {v[2], v[3], v[4], v[5]};
  }
  CombustionTable t;
  for (auto& [k, _] : rows) { t.p_.push_back(k.first); t.of_.push_back(k.second); }
  auto uniq = [](std::vector<double>& g) { std::sort(g.begin(), g.end()); g.erase(std::unique(g.begin(), g.end()), g.end()); };
  uniq(t.p_); uniq(t.of_);
  if (t.p_.size() < 2 || t.of_.size() < 2 || rows.size() != t.p_.size() * t.of_.size())
    throw std::runtime_error(path + ": table is not a full rectangular grid in (p, O/F)");
  t.pg_.g = t.p_;
  t.og_.g = t.of_;
  t.pg_.index();
  t.og_.index();
  for (double p : t.p_)
    for (double of : t.of_) {
      auto& r = rows.at({p, of});
      t.val_.insert(t.val_.end(), r.begin(), r.end());
    }
  return t;
}

}  // namespace lpesim::model
