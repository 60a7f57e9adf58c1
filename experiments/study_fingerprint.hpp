#pragma once
// What a study's rows were made with, so that a study resumes only where nothing changed: the
// program each case runs (its bytes) and the inputs (the engine file, its combustion table, the
// sweep file, every scenario file), each as an FNV-1a 64 hash of its contents, and --quick
// (which sets the wall-time limit of every case). A resumed study keeps the rows its folder
// holds (study.hpp); rows of another build or of other inputs would pass for this one's.
#include <string>
#include <vector>

namespace lpesim::experiments {

struct FingerprintInput {
  std::string label, path;  // "program", "engine", ...; the file hashed
};

// One line per input, "label name hash" (the file's name, not its folder: a moved study or
// source tree still resumes), then "quick true|false". Throws std::runtime_error naming a file
// that cannot be read.
std::string study_fingerprint(const std::vector<FingerprintInput>& inputs, bool quick);

// Claims dir for a study with fingerprint fp: writes dir/fingerprint.txt, unless dir/runs
// already holds a finished case (a row.tsv) made with another fingerprint (or none: an older
// lpesim's). Returns "" when the study may run there, else why not.
std::string claim_study_dir(const std::string& dir, const std::string& fp);

}  // namespace lpesim::experiments
