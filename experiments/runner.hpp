#pragma once
// The experiments runner: the runs of a declaration (declaration.hpp), each sm::run_param on its
// mesh, each giving one JSON record. sm_experiment runs declarations read from files;
// sm_time_param and bench_newton translate their command lines into a declaration and run it here
// with their own record writer (one JSON array) and tables.
//
// Every run is sm::run_param on the mesh; its record is sm::param_stats without the trace, plus
// the experiment, declaration, run key and index, model name, level of detail, Loop subdivision,
// the paper's numbers for the row, the time limit in effect, shared_start and local_unfold, the load
// average before and after the run, the run's peak resident memory (peak_rss_mib: VmHWM, reset
// before the run where the kernel allows) and the shard. The record's file name is the run key
// (mesh, init, solver label, constraint mode, repeat), so sharded or repeated batches write distinct
// files and merging is a union of folders. --shard I/N (0 <= I < N) runs the runs whose matrix
// index is I modulo N. --only KEY (repeatable) runs only the runs of those keys (each must be a run
// key of the matrix, as --list prints them): rerunning chosen rows of a table; only the meshes of
// those runs are loaded (one workflow job per run loads one mesh).
// --list prints the shard's run keys and runs nothing; --list-json loads the meshes and prints the
// shard's runs with their sizes as one JSON object (the Snakemake workflow, experiments/workflow/,
// schedules from it).
// --skip-existing leaves runs whose record file already exists and is a record of the run
// (resuming an interrupted batch); a file that is not (cut short, not JSON) is run again.
#include <functional>
#include <string>
#include <vector>

#include "declaration.hpp"

namespace sm::experiment {

struct RunOptions {
  std::string program = "sm_experiment";  ///< names the program in every message
  std::string out;                        ///< records go to out/<name>/<run key>.json
  int shard_i = 0, shard_n = 1;           ///< runs whose matrix index is shard_i modulo shard_n
  std::vector<std::string> only;          ///< run keys to run (empty: all)
  double time_limit_s = -1;               ///< per-run solver limit; < 0: the solver's or the declaration's
  bool skip_existing = false;
  enum class Mode { Run, List, ListJson, Check } mode = Mode::Run;
  /// false (sm_experiment): every mesh is loaded and checked before any run, and one that cannot be
  /// refuses the declaration (exit 2); a run without a valid start is recorded (invalid_start).
  /// true (sm_time_param, bench_newton): each mesh is loaded before its first run; one that cannot
  /// be read or is refused, or (shared_start) whose start is not a valid map, is reported and its
  /// runs are left out; the others run, and the exit code is 2.
  bool skip_bad_meshes = false;
  /// Given: what the program does with each record instead of writing out/<name>/<key>.json and
  /// the progress line; called after every run. Throws (IOError) when the record cannot be kept:
  /// the runner stops with exit 4 and the message.
  std::function<void(const RunSpec&, const ParamRun&, const json& record)> on_record;
  /// skip_bad_meshes: called for a mesh whose shared start is not a valid map (after the message).
  std::function<void(const MeshDecl&, const InitResult& start)> on_no_start;
};

/// Reads the declaration at file and runs (or lists, or checks) the runs options select. Returns
/// the program's exit code (0 done; 2 bad declaration or mesh; 3 data folder missing; 4 an output
/// cannot be written) after printing what went wrong to stderr.
int run_matrix(const std::string& file, const RunOptions& options);

/// The same for a declaration already read or built (sm_time_param, bench_newton: from their
/// arguments, path empty: then the record's "declaration" is null and mesh files are paths as
/// given when data_dir is empty).
int run_declaration(const Declaration& d, const RunOptions& options);

}  // namespace sm::experiment
