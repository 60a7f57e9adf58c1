#pragma once
// The study tests' CSV reading: a line's fields (RFC 4180 quotes: commas inside quotes stay in
// the field), and a file's rows as column -> text (lines starting with '#' skipped).
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace lpesim::testing {

// keep_quotes: the fields as written (quote characters kept, so that joining them with commas
// gives the line back); else their text.
inline std::vector<std::string> csv_fields(const std::string& line, bool keep_quotes = false) {
  std::vector<std::string> f;
  std::string cur;
  bool q = false;
  for (char c : line) {
    if (c == '"') {
      q = !q;
      if (!keep_quotes) continue;
    }
    if (c == ',' && !q) f.push_back(cur), cur.clear();
    else cur += c;
  }
  f.push_back(cur);
  return f;
}

inline std::vector<std::map<std::string, std::string>> csv_rows(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::map<std::string, std::string>> rows;
  std::vector<std::string> head;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> f = csv_fields(line);
    if (head.empty()) {
      head = f;
      continue;
    }
    std::map<std::string, std::string> r;
    for (size_t i = 0; i < head.size() && i < f.size(); ++i) r[head[i]] = f[i];
    rows.push_back(r);
  }
  return rows;
}

}  // namespace lpesim::testing
