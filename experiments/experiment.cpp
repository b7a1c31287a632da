// sm_experiment: runs a declared matrix of parameterization runs and merges their records.
//
//   sm_experiment FILE.json [--shard I/N] [--only KEY]... [--out DIR] [--time-limit S] [--skip-existing]
//                           [--list | --list-json | --check]
//   sm_experiment merge DIR... --csv OUT.csv [--md OUT.md] [--fit] [--plot OUT.png] [--title T]
//                        [--constraints per-face|paper]
//   sm_experiment pairs FILE.json ...; sm_experiment merge-pairs DIR... (feature_pairs.hpp)
//
// The program only: arguments (CLI11), messages, exit codes. The parts: declaration.hpp (the
// declaration format and its checks, the matrix of runs), runner.hpp (running them, the records),
// merge.hpp (the tables), feature_pairs.hpp (Table 3's pairs).
//
// Exit codes: 0 done; 1 usage error; 2 bad declaration or records; 3 the data folder is missing;
// 4 an output cannot be written.
#include <iostream>
#include <string>
#include <vector>

#include "declaration.hpp"
#include "experiment_common.hpp"
#include "feature_pairs.hpp"
#include "merge.hpp"
#include "program_args.hpp"
#include "runner.hpp"

#ifndef SM_SOURCE_DIR
#define SM_SOURCE_DIR "."
#endif

namespace {

using namespace sm::experiment;

const char* kUsage =
    "usage: sm_experiment FILE.json [--shard I/N] [--only KEY]... [--out DIR] [--time-limit S] [--skip-existing]\n"
    "                               [--list | --list-json | --check]\n"
    "       sm_experiment merge DIR... --csv OUT.csv [--md OUT.md] [--fit] [--plot OUT.png] [--title T]\n"
    "                               [--constraints per-face|paper]\n"
    "       sm_experiment pairs FILE.json [--out DIR] [--skip-existing] [--check]   (feature pairs, Table 3)\n"
    "       sm_experiment merge-pairs DIR... --csv OUT.csv [--md OUT.md]\n"
    "  --shard I/N      run every N-th run of the matrix, starting at index I (0 <= I < N)\n"
    "  --only KEY       run only the run of this key (repeatable; a key of the matrix, as --list prints)\n"
    "  --out DIR        records go to DIR/<name>/ (default: the source tree's results/experiments,\n"
    "                   " SM_SOURCE_DIR "/results/experiments)\n"
    "  --time-limit S   per-run solver limit in seconds, in [0, 1e9] (overrides the declaration's time_limit_s)\n"
    "  --skip-existing  leave runs whose record file exists and is a record of the run\n"
    "  --list           print the shard's run keys; run nothing\n"
    "  --list-json      load and check every mesh, then print the shard's runs as JSON (key, mesh, |V|, |F|,\n"
    "                   solver, init, constraints, repeat; for workflow engines); run nothing\n"
    "  --check          check the declaration and load every mesh; run nothing\n"
    "  merge: union of the records under DIR..., one CSV row per run, Markdown tables;\n"
    "         --fit scaling exponents against |V|; --plot time vs |V| per solver (gnuplot PNG, with\n"
    "         OUT.png.dat and OUT.png.gp beside it); --constraints keeps the records of that mode\n";

const sm::ProgramUsage kProgram{"sm_experiment", kUsage};

int usage_error(const std::string& msg) { return kProgram.error(msg); }

int run_command(int argc, char** argv) {
  CLI::App app{"sm_experiment"};
  sm::use_own_usage(app);
  RunOptions o;
  o.out = std::string(SM_SOURCE_DIR) + "/results/experiments";
  std::string file, shard, time_limit;
  bool list = false, list_json = false, check = false;
  app.add_option("file", file);
  app.add_option("--shard", shard);
  app.add_option("--out", o.out);
  app.add_option("--time-limit", time_limit);
  app.add_option("--only", o.only)->allow_extra_args(false);  // one key per --only
  app.add_flag("--skip-existing", o.skip_existing);
  auto* l = app.add_flag("--list", list);
  auto* lj = app.add_flag("--list-json", list_json)->excludes(l);
  app.add_flag("--check", check)->excludes(l)->excludes(lj);
  if (const int rc = sm::parse_arguments(app, argc, argv, kProgram); rc >= 0) return rc;
  if (file.empty()) return usage_error("no declaration FILE.json given");
  if (!shard.empty()) {
    const auto slash = shard.find('/');
    try {
      if (slash == std::string::npos) throw std::invalid_argument(shard);
      size_t p1 = 0, p2 = 0;
      o.shard_i = std::stoi(shard.substr(0, slash), &p1);
      o.shard_n = std::stoi(shard.substr(slash + 1), &p2);
      if (p1 != slash || p2 != shard.size() - slash - 1) throw std::invalid_argument(shard);
    } catch (const std::exception&) {
      return usage_error("--shard expects I/N, got '" + shard + "'");
    }
    if (o.shard_n < 1 || o.shard_i < 0 || o.shard_i >= o.shard_n) return usage_error("--shard I/N needs 0 <= I < N");
  }
  if (!time_limit.empty()) {
    try {
      o.time_limit_s = sm::parse_number_arg("--time-limit", time_limit, 0, kMaxSeconds);  // finite: not inf
    } catch (const std::invalid_argument& e) {
      return usage_error(e.what());
    }
  }
  o.mode = list ? RunOptions::Mode::List
           : list_json ? RunOptions::Mode::ListJson
           : check     ? RunOptions::Mode::Check
                       : RunOptions::Mode::Run;
  return run_matrix(file, o);
}

int merge_command(int argc, char** argv) {
  CLI::App app{"sm_experiment merge"};
  sm::use_own_usage(app);
  MergeOptions o;
  app.add_option("dirs", o.dirs);
  app.add_option("--csv", o.csv);
  app.add_option("--md", o.md);
  app.add_option("--plot", o.plot);
  app.add_option("--title", o.title);
  app.add_option("--constraints", o.constraints);
  app.add_flag("--fit", o.fit);
  if (const int rc = sm::parse_arguments(app, argc, argv, kProgram); rc >= 0) return rc;
  if (o.dirs.empty()) return usage_error("merge needs at least one DIR");
  if (o.csv.empty() && o.md.empty() && o.plot.empty()) return usage_error("merge needs --csv, --md or --plot");
  if (!o.constraints.empty()) {
    try {
      parse_constraints(o.constraints);
    } catch (const std::invalid_argument& e) {
      return usage_error(std::string("--constraints: ") + e.what());
    }
  }
  try {
    return merge_records(o);
  } catch (const UsageError& e) {
    return usage_error(e.what());
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string sub = argc >= 2 ? argv[1] : "";
  if (sub == "merge") return merge_command(argc - 1, argv + 1);
  if (sub == "pairs") return sm::run_feature_pairs(argc, argv);
  if (sub == "merge-pairs") return sm::merge_feature_pairs(argc, argv);
  return run_command(argc, argv);
}
