#pragma once
// sm_experiment's runner: the runs of a declaration (declaration.hpp), each sm::run_param on its
// mesh, each writing one JSON record.
//
// Every run is sm::run_param on the mesh; its record is sm::param_stats without the trace, plus
// the experiment, run key and index, model name, level of detail, the paper's numbers for the
// row, the load average before and after the run, the run's peak resident memory (peak_rss_mib:
// VmHWM, reset before the run where the kernel allows) and the shard. The record's file name is the
// run key (mesh, init, solver label, constraint mode, repeat), so sharded or repeated batches
// write distinct files and merging is a union of folders. --shard I/N (0 <= I < N) runs the runs
// whose matrix index is I modulo N. --only KEY (repeatable) runs only the runs of those keys (each
// must be a run key of the matrix, as --list prints them): rerunning chosen rows of a table; only
// the meshes of those runs are loaded (one workflow job per run loads one mesh).
// --list prints the shard's run keys and runs nothing; --list-json loads the meshes and prints the
// shard's runs with their sizes as one JSON object (the Snakemake workflow, experiments/workflow/,
// schedules from it).
// --skip-existing leaves runs whose record file already exists and is a record of the run
// (resuming an interrupted batch); a file that is not (cut short, not JSON) is run again.
#include <string>
#include <vector>

namespace sm::experiment {

struct RunOptions {
  std::string out;                ///< records go to out/<name>/<run key>.json
  int shard_i = 0, shard_n = 1;   ///< runs whose matrix index is shard_i modulo shard_n
  std::vector<std::string> only;  ///< run keys to run (empty: all)
  double time_limit_s = -1;       ///< per-run solver limit; < 0: the declaration's
  bool skip_existing = false;
  enum class Mode { Run, List, ListJson, Check } mode = Mode::Run;
};

/// Reads the declaration at file and runs (or lists, or checks) the runs options select. Returns
/// the program's exit code (0 done; 2 bad declaration or mesh; 3 data folder missing; 4 an output
/// cannot be written) after printing what went wrong to stderr.
int run_matrix(const std::string& file, const RunOptions& options);

}  // namespace sm::experiment
