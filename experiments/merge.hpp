#pragma once
// sm_experiment merge: the records of runs (runner.hpp) into tables.
//
// merge reads every *.json record under the given folders (a record seen twice, same experiment
// and run key, is counted once) and writes one CSV row per run and a Markdown report: the runs,
// the Laplacian-vs-barycentric ratios, the cost of the paper's constraint rows, a per-back-end
// comparison against ipopt, and with --fit the log-log least-squares exponents of time and
// iterations against |V| per (solver, init, constraints), over the runs that converged (the
// others' times are censored and are listed). --plot draws time against |V| per solver (gnuplot;
// filled: converged, open: stopped at a limit with a valid map; invalid ends are not drawn).
// --constraints keeps only the records of that constraint mode. A folder with no record, or no
// record left by --constraints, is an error (exit 2), not an empty table. The outputs are checked
// before anything is read (writable, distinct, none of them an input) and written only once all
// is computed and gnuplot has drawn: each to a temporary name, all moved into place at the end, so
// a failure leaves every existing output as it was. CSV fields are quoted per RFC 4180; gnuplot is
// run without a shell, and every name in its script is a quoted gnuplot string.
//
// Exit codes: 0 done; 1 usage error; 2 bad declaration or records; 3 the data folder is missing;
// 4 an output cannot be written.
#include "feature_pairs.hpp"
#include <filesystem>
#include <string>
#include <vector>

namespace sm::experiment {

struct MergeOptions {
  std::vector<std::string> dirs;  ///< folders of records (read recursively)
  std::string csv, md, plot;      ///< outputs; at least one
  std::string title = "sm_experiment merge";
  std::string constraints;        ///< "": every record; else only those of this mode
  bool fit = false;               ///< scaling exponents against |V|
};

/// Merges; returns the exit code (0; 2 bad or no records; 4 an output cannot be written) after
/// printing what went wrong. Throws UsageError (declaration.hpp) for options that cannot work
/// together (outputs naming one file, an output that is an input).
int merge_records(const MergeOptions& options);

/// The file at path is a run record (merge can read it) of the run key. False, with why, if not.
bool usable_record(const std::filesystem::path& path, const std::string& key, std::string& why);

}  // namespace sm::experiment
