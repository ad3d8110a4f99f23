// `coordinator analyse JOURNAL [--out DIR]`: the recorded scene's analysis from a FULL journal.
#pragma once

#include <string>

namespace qs::coord {

// Feeds the scene's analysis with the journal's reports and accepted outputs and writes its CSV
// files and analysis.json (metrics, parameters) into `out_dir` (default JOURNAL.analysis); prints
// the metrics. Returns 0; throws ConfigError (exit 2) for a journal it cannot analyse.
int analyse(const std::string& journal_path, const std::string& out_dir);

}  // namespace qs::coord
