#pragma once
// The rows both study modes write (the comparison study, study.cpp, and the Monte Carlo at
// scale, study_population.cpp): a row is column -> text; numbers as %.9g (what history.csv
// holds), an empty cell for a non-finite one; CSV quoting as RFC 4180 has it.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "experiments/history.hpp"

namespace lpesim::experiments::study_rows {

using Row = std::map<std::string, std::string>;

inline std::string num(double v) {
  if (!std::isfinite(v)) return "";
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}
inline std::string get(const Row& r, const std::string& k) {
  auto it = r.find(k);
  return it == r.end() ? "" : it->second;
}
inline double as_num(const Row& r, const std::string& k) {
  const std::string v = get(r, k);
  return v.empty() ? std::nan("") : std::strtod(v.c_str(), nullptr);
}
inline std::string csv(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) {
    if (c == '"') o += '"';  // a quote doubled
    o += c;
  }
  return o += '"';
}
// header, then the columns' names, then one line per row (written atomically).
inline void write_csv(const std::string& path, const std::vector<std::string>& cols, const std::vector<Row>& rows,
                      const std::string& header) {
  std::string t = header;
  // Appended piece by piece: ("," + field) made a temporary per field, and GCC 12 warned about
  // it (-Wrestrict, a false positive inside libstdc++: GCC bug 105651).
  for (size_t i = 0; i < cols.size(); ++i) {
    if (i) t += ',';
    t += cols[i];
  }
  t += '\n';
  for (const Row& r : rows) {
    for (size_t i = 0; i < cols.size(); ++i) {
      if (i) t += ',';
      t += csv(get(r, cols[i]));
    }
    t += '\n';
  }
  write_file_atomically(path, t);
}

}  // namespace lpesim::experiments::study_rows
