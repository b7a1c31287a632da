// sm_experiment: runs a declared matrix of parameterization runs and merges their records.
//
//   sm_experiment FILE.json [--shard I/N] [--out DIR] [--time-limit S] [--skip-existing] [--list | --check]
//   sm_experiment merge DIR... --csv OUT.csv [--md OUT.md] [--fit] [--plot OUT.png] [--title T]
//                        [--constraints per-face|paper]
//
// A declaration (experiments/tables/*.json) names the matrix
//   meshes x constraint modes x solvers x inits x repeats
// in that (deterministic) order. Fields (no others are accepted):
//   name         the experiment; records go to DIR/<name>/ (DIR: --out, default the source tree's
//                results/experiments: SM_SOURCE_DIR, compiled in)
//   description  free text
//   data_dir     folder of the mesh files, relative to the repository root unless absolute
//                (default ../shared/data/meshes)
//   meshes       each either a string (a file in data_dir, or gen:icosphere:L / gen:bumpy:L) or an
//                object {"file": F, "target_vertices": N, "name": MODEL, "paper": {INIT: {"iterations": I,
//                "time_s": T, "V": .., "F": .., "C": ..}}}: with target_vertices the mesh is decimated
//                (sm::decimate_to_vertices, OpenMesh's Decimater) to a level of detail of that size
//   inits        laplace | barycentric | tutte | auto
//   solvers      each a back-end name (see `spheremorph solvers`) or {"name": B, "label": L,
//                "options": {KEY: VALUE}, "allow_invalid_start": true} (back-end options, e.g.
//                nlopt's algorithm; allow_invalid_start: solve from a start that is not a valid map,
//                as `param --allow-invalid-start`, only for a back-end that accepts_invalid_start;
//                it does not change the label: a valid start is solved the same either way)
//   constraints  per-face | paper (default ["per-face"])
//   repeats      runs of each cell (default 1)
//   time_limit_s per-run solver wall-clock limit (default 0: none; --time-limit overrides)
//   max_iterations  solver iteration limit (default: the library's)
//
// Every run is sm::run_param on the mesh; its record is sm::param_stats without the trace, plus
// the experiment, run key and index, model name, level of detail, the paper's numbers for the
// row, the load average before and after the run and the shard. The record's file name is the
// run key (mesh, init, solver label, constraint mode, repeat), so sharded or repeated batches
// write distinct files and merging is a union of folders. --shard I/N (0 <= I < N) runs the runs
// whose matrix index is I modulo N. --only KEY (repeatable) runs only the runs of those keys (each
// must be a run key of the matrix, as --list prints them): rerunning chosen rows of a table; only
// the meshes of those runs are loaded (one workflow job per run loads one mesh).
// --list prints the shard's run keys and runs nothing.
// --skip-existing leaves runs whose record file already exists and is a record of the run
// (resuming an interrupted batch); a file that is not (cut short, not JSON) is run again.
// --check checks the declaration (below) and its meshes, and runs nothing.
//
// Before anything runs the whole declaration is checked (one JSON object and nothing after it, no
// key twice in an object, fields and their types, integers where integers are meant, the paper's
// numbers as merge reads them, solver names and options, init and constraint names, that every
// mesh file exists and loads, that every level of detail is reached); a bad declaration is refused
// with a message naming the file and the field, and nothing is written.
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

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "decimate.hpp"
#include "errors.hpp"
#include "experiment_common.hpp"
#include "pipeline.hpp"
#include "shapes.hpp"
#include "timing.hpp"

#ifndef SM_SOURCE_DIR
#define SM_SOURCE_DIR "."
#endif

namespace {

using namespace sm;
namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

const char* kUsage =
    "usage: sm_experiment FILE.json [--shard I/N] [--only KEY]... [--out DIR] [--time-limit S] [--skip-existing]\n"
    "                               [--list | --check]\n"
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
    "  --check          check the declaration and load every mesh; run nothing\n"
    "  merge: union of the records under DIR..., one CSV row per run, Markdown tables;\n"
    "         --fit scaling exponents against |V|; --plot time vs |V| per solver (gnuplot PNG, with\n"
    "         OUT.png.dat and OUT.png.gp beside it); --constraints keeps the records of that mode\n";

[[noreturn]] void usage_error(const std::string& msg) {
  std::cerr << "sm_experiment: " << msg << "\n" << kUsage;
  std::exit(1);
}

/// A refused declaration: message already names the file.
struct DeclarationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
struct MissingData : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// ---------------------------------------------------------------------------------------------
// Declaration

struct MeshDecl {
  std::string file;         ///< as declared: a file name in data_dir or gen:KIND:L
  int target_vertices = 0;  ///< > 0: decimate to this |V|
  std::string model;        ///< display name
  std::string key;          ///< file-name-safe id
  json paper = json::object();
  bool generated() const { return is_generated_spec(file); }
  std::string spec() const { return target_vertices > 0 ? file + "@" + std::to_string(target_vertices) : file; }
};

struct SolverDecl {
  std::string name, label;
  std::vector<std::pair<std::string, std::string>> options;
  bool allow_invalid_start = false;
};

struct Declaration {
  std::string path, name, description;
  fs::path data_dir;
  std::vector<MeshDecl> meshes;
  std::vector<InitMethod> inits;
  std::vector<SolverDecl> solvers;
  std::vector<ConstraintMode> constraints;
  int repeats = 1;
  double time_limit_s = 0;
  int max_iterations = -1;
};

struct RunSpec {
  int index = 0;
  size_t mesh = 0, solver = 0;
  InitMethod init = InitMethod::Laplace;
  ConstraintMode constraints = ConstraintMode::PerFace;
  int repeat = 0;
  std::string key;
};

std::string safe_key(const std::string& s) {
  std::string k;
  for (char c : s) k += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '-';
  return k;
}

/// "a string", "an object", ... for messages (nlohmann's type_error names neither the field nor the file).
std::string got(const json& v) {
  if (v.is_string()) return "a string";
  if (v.is_number()) return "a number";
  if (v.is_boolean()) return "a boolean";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}

/// A number as JSON wrote it (for a range message), anything else by its type.
std::string got_value(const json& v) { return v.is_number() ? v.dump() : got(v); }

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  if (!in || !(s << in.rdbuf())) throw DeclarationError(path + ": cannot be read");
  return s.str();
}

/// The whole text as one JSON value. Content after the value is an error (a stream read stops
/// after the value and ignored the rest), and so is a key given twice in one object (nlohmann keeps
/// the last silently, so a declaration naming a field twice would run with one of the two).
/// Throws DeclarationError "PATH: not JSON: ..." or "PATH: key 'K' appears twice in one object".
json parse_json_text(const std::string& text, const std::string& path) {
  std::vector<std::set<std::string>> open;  // the keys seen so far of each object being parsed
  std::string twice;
  const json::parser_callback_t cb = [&](int, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::object_start) {
      open.emplace_back();
    } else if (event == json::parse_event_t::object_end) {
      if (!open.empty()) open.pop_back();
    } else if (event == json::parse_event_t::key && !open.empty()) {
      const std::string k = parsed.get<std::string>();
      if (!open.back().insert(k).second && twice.empty()) twice = k;
    }
    return true;
  };
  json j;
  try {
    j = json::parse(text, cb);
  } catch (const json::exception& e) {
    throw DeclarationError(path + ": not JSON: " + e.what());
  }
  if (!twice.empty()) throw DeclarationError(path + ": key '" + twice + "' appears twice in one object");
  return j;
}

// Typed fields of a declaration object: a wrong type or a value out of range is refused naming
// the field, where it is (`where`: empty at the top level, else e.g. " of mesh bunny.obj") and the file.
constexpr long long kIntMax = std::numeric_limits<int>::max();
constexpr double kMaxSeconds = 1e9;  // finite: a solver's clock cannot hold inf (or 1e300 s)
constexpr double kMaxRuns = 1e6;     // a matrix beyond this is a typo (and would not fit in memory)

std::string fmt_count(double n) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(0) << n;
  return s.str();
}

DeclarationError field_error(const std::string& path, const std::string& key, const std::string& where,
                             const std::string& what) {
  return DeclarationError(path + ": field '" + key + "'" + where + " must be " + what);
}

std::string string_field(const json& j, const std::string& key, const std::string& def, const std::string& where,
                         const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  if (!v.is_string()) throw field_error(path, key, where, "a string, got " + got(v));
  return v.get<std::string>();
}

/// An int field in [lo, INT_MAX]. JSON's 5.0 or 1e3 is a float, not an integer: refused rather
/// than truncated, as is a number beyond int (which a conversion would wrap).
int integer_field(const json& j, const std::string& key, int def, int lo, const std::string& where,
                  const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  const std::string range = "an integer in [" + std::to_string(lo) + ", " + std::to_string(kIntMax) + "], got ";
  const bool in_range =
      v.is_number_unsigned()
          ? v.get<unsigned long long>() <= static_cast<unsigned long long>(kIntMax) && v.get<long long>() >= lo
          : v.is_number_integer() && v.get<long long>() >= lo && v.get<long long>() <= kIntMax;
  if (!in_range) throw field_error(path, key, where, range + got_value(v));
  return static_cast<int>(v.get<long long>());
}

double seconds_field(const json& j, const std::string& key, double def, const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  if (!v.is_number() || !(v.get<double>() >= 0 && v.get<double>() <= kMaxSeconds))
    throw field_error(path, key, "", "a number of seconds in [0, 1e9], got " + got_value(v));
  return v.get<double>();
}

/// An entry of an array of names ("inits", "constraints").
std::string string_entry(const json& v, const std::string& array, const std::string& path) {
  if (!v.is_string()) throw DeclarationError(path + ": every entry of '" + array + "' must be a string, got " + got(v));
  return v.get<std::string>();
}

/// The paper's numbers of a mesh, {INIT: {"iterations": I, "time_s": T, "V": .., "F": .., "C": ..}},
/// checked as merge reads them later (numbers, under a known init), so that a typo is refused
/// before the runs rather than after them.
void check_paper(const json& paper, const std::string& mesh, const std::string& path) {
  const std::string where = path + ": mesh " + mesh + ": 'paper'";
  if (!paper.is_object())
    throw DeclarationError(where + " must be an object {INIT: {\"iterations\": I, \"time_s\": T, ...}}, got " +
                           got(paper));
  const std::set<std::string> fields = {"iterations", "time_s", "V", "F", "C"};
  for (const auto& kv : paper.items()) {
    try {
      parse_init_method(kv.key());
    } catch (const std::invalid_argument& e) {
      throw DeclarationError(where + ": " + e.what());
    }
    const json& nums = kv.value();
    if (!nums.is_object())
      throw DeclarationError(where + ": '" + kv.key() + "' must be an object of iterations, time_s, V, F, C, got " +
                             got(nums));
    for (const auto& f : nums.items()) {
      if (!fields.count(f.key()))
        throw DeclarationError(where + ": unknown field '" + f.key() + "' in '" + kv.key() +
                               "' (expected iterations, time_s, V, F, C)");
      if (!f.value().is_number() || !(f.value().get<double>() >= 0))
        throw DeclarationError(where + ": '" + kv.key() + "." + f.key() + "' must be a number >= 0, got " +
                               got_value(f.value()));
    }
  }
}

void check_fields(const json& j, const std::set<std::string>& allowed, const std::string& where,
                  const std::string& path) {
  for (const auto& kv : j.items())
    if (!allowed.count(kv.key()))
      throw DeclarationError(path + ": unknown field '" + kv.key() + "' in " + where);
}

std::string value_string(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) {
    std::ostringstream s;
    s.precision(17);
    s << v.get<double>();
    return s.str();
  }
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  throw std::invalid_argument("not a string or number");
}

ConstraintMode parse_constraints(const std::string& s) {
  if (s == "per-face") return ConstraintMode::PerFace;
  if (s == "paper") return ConstraintMode::Paper;
  throw std::invalid_argument("constraints must be per-face or paper, not '" + s + "'");
}

Declaration read_declaration(const std::string& path) {
  const json j = parse_json_text(read_text(path), path);
  if (!j.is_object()) throw DeclarationError(path + ": expected a JSON object, got " + got(j));
  check_fields(j, {"name", "description", "data_dir", "meshes", "inits", "solvers", "constraints", "repeats",
                   "time_limit_s", "max_iterations"},
               "the declaration", path);
  Declaration d;
  d.path = path;
  auto need = [&](const char* k) -> const json& {
    if (!j.contains(k)) throw DeclarationError(path + ": missing field '" + std::string(k) + "'");
    return j.at(k);
  };
  auto fail = [&](const std::string& what) -> DeclarationError { return DeclarationError(path + ": " + what); };
  try {
    need("name");
    d.name = string_field(j, "name", "", "", path);
    if (d.name.empty() || safe_key(d.name) != d.name) throw fail("name must be non-empty and file-name safe");
    d.description = string_field(j, "description", "", "", path);
    const std::string dd = string_field(j, "data_dir", "../shared/data/meshes", "", path);
    d.data_dir = fs::path(dd).is_absolute() ? fs::path(dd) : fs::path(SM_SOURCE_DIR) / dd;

    const json& meshes = need("meshes");
    if (!meshes.is_array() || meshes.empty()) throw fail("'meshes' must be a non-empty array");
    std::set<std::string> keys;
    for (const json& m : meshes) {
      MeshDecl md;
      if (m.is_string()) {
        md.file = m.get<std::string>();
      } else if (m.is_object()) {
        check_fields(m, {"file", "target_vertices", "name", "paper"}, "a mesh", path);
        if (!m.contains("file")) throw fail("a mesh object needs 'file'");
        md.file = string_field(m, "file", "", " of a mesh", path);
        const std::string of = " of mesh " + md.file;
        md.target_vertices = integer_field(m, "target_vertices", 0, 4, of, path);
        md.model = string_field(m, "name", "", of, path);
        if (m.contains("paper")) {
          md.paper = m.at("paper");
          check_paper(md.paper, md.file, path);
        }
      } else {
        throw fail("a mesh must be a string or an object, got " + got(m));
      }
      if (md.file.empty()) throw fail("empty mesh name");
      const std::string stem = md.generated() ? md.file : fs::path(md.file).stem().string();
      if (md.model.empty())
        md.model = md.target_vertices > 0 ? stem + "@" + std::to_string(md.target_vertices) : stem;
      md.key = safe_key(md.target_vertices > 0 ? stem + "-lod" + std::to_string(md.target_vertices) : stem);
      if (!keys.insert(md.key).second) throw fail("mesh " + md.spec() + " is declared twice");
      d.meshes.push_back(md);
    }

    const json& inits = need("inits");
    if (!inits.is_array() || inits.empty()) throw fail("'inits' must be a non-empty array");
    for (const json& i : inits) {
      try {
        d.inits.push_back(parse_init_method(string_entry(i, "inits", path)));
      } catch (const std::invalid_argument& e) {
        throw fail(std::string("inits: ") + e.what());
      }
    }

    const json& solvers = need("solvers");
    if (!solvers.is_array() || solvers.empty()) throw fail("'solvers' must be a non-empty array");
    std::set<std::string> labels;
    for (const json& s : solvers) {
      SolverDecl sd;
      if (s.is_string()) {
        sd.name = s.get<std::string>();
      } else if (s.is_object()) {
        check_fields(s, {"name", "label", "options", "allow_invalid_start"}, "a solver", path);
        if (!s.contains("name")) throw fail("a solver object needs 'name'");
        sd.name = string_field(s, "name", "", " of a solver", path);
        sd.label = string_field(s, "label", "", " of solver " + sd.name, path);
        if (s.contains("allow_invalid_start")) {
          if (!s.at("allow_invalid_start").is_boolean())
            throw field_error(path, "allow_invalid_start", " of solver " + sd.name,
                              "true or false, got " + got(s.at("allow_invalid_start")));
          sd.allow_invalid_start = s.at("allow_invalid_start").get<bool>();
        }
        if (s.contains("options")) {
          if (!s.at("options").is_object()) throw fail("solver " + sd.name + ": 'options' must be an object");
          for (const auto& kv : s.at("options").items()) {
            try {
              sd.options.emplace_back(kv.key(), value_string(kv.value()));
            } catch (const std::exception&) {
              throw fail("solver " + sd.name + ": option " + kv.key() + " must be a string or number, got " +
                         got(kv.value()));
            }
          }
        }
      } else {
        throw fail("a solver must be a string or an object, got " + got(s));
      }
      if (sd.label.empty()) {
        sd.label = sd.name;
        for (const auto& [k, v] : sd.options) sd.label += "-" + v;
      }
      sd.label = safe_key(sd.label);
      const auto backend = create_backend(sd.name);
      if (!backend) throw fail("unknown or not compiled-in solver '" + sd.name + "'");
      if (sd.allow_invalid_start && !backend->info().accepts_invalid_start)
        throw fail("solver " + sd.name + ": allow_invalid_start, but the " + sd.name +
                   " back-end cannot start from a map that is not valid (see `spheremorph solvers`: accepts_invalid_start)");
      if (!labels.insert(sd.label).second) throw fail("solver label " + sd.label + " is declared twice");
      d.solvers.push_back(sd);
    }

    if (j.contains("constraints")) {
      const json& c = j.at("constraints");
      if (!c.is_array() || c.empty()) throw fail("'constraints' must be a non-empty array");
      for (const json& m : c) {
        try {
          d.constraints.push_back(parse_constraints(string_entry(m, "constraints", path)));
        } catch (const std::invalid_argument& e) {
          throw fail(e.what());
        }
      }
    } else {
      d.constraints.push_back(ConstraintMode::PerFace);
    }
    d.repeats = integer_field(j, "repeats", 1, 1, "", path);
    d.time_limit_s = seconds_field(j, "time_limit_s", 0.0, path);
    d.max_iterations = integer_field(j, "max_iterations", -1, 1, "", path);
    const double runs = static_cast<double>(d.meshes.size()) * d.constraints.size() * d.solvers.size() *
                        d.inits.size() * d.repeats;
    if (runs > kMaxRuns)
      throw fail("the matrix has " + fmt_count(runs) + " runs (meshes x constraints x solvers x inits x repeats), "
                 "more than " + fmt_count(kMaxRuns));
  } catch (const json::exception& e) {
    throw fail(std::string("a field has the wrong type: ") + e.what());
  }
  return d;
}

std::vector<RunSpec> build_matrix(const Declaration& d) {
  std::vector<RunSpec> runs;
  for (size_t m = 0; m < d.meshes.size(); ++m)
    for (ConstraintMode c : d.constraints)
      for (size_t s = 0; s < d.solvers.size(); ++s)
        for (InitMethod i : d.inits)
          for (int r = 0; r < d.repeats; ++r) {
            RunSpec rs;
            rs.index = static_cast<int>(runs.size());
            rs.mesh = m, rs.solver = s, rs.init = i, rs.constraints = c, rs.repeat = r;
            rs.key = d.meshes[m].key + "__" + to_string(i) + "__" + d.solvers[s].label + "__" + to_string(c) +
                     "__r" + std::to_string(r);
            runs.push_back(rs);
          }
  return runs;
}

ParamRequest make_request(const Declaration& d, const RunSpec& rs, double time_limit_s) {
  ParamRequest req;
  req.init = rs.init;
  req.solver = d.solvers[rs.solver].name;
  req.constraints = rs.constraints;
  req.solver_options.time_limit_s = time_limit_s;
  if (d.max_iterations > 0) req.solver_options.max_iterations = d.max_iterations;
  req.solver_options.backend_options = d.solvers[rs.solver].options;
  req.solver_options.keep_trace = false;
  req.allow_invalid_start = d.solvers[rs.solver].allow_invalid_start;
  return req;
}

/// Back-end options are only checked by a solve: one on an octahedron, one iteration.
void probe_solver_options(const Declaration& d) {
  TriMesh oct = shapes::octahedron();
  for (const SolverDecl& s : d.solvers) {
    if (s.options.empty()) continue;
    ParamRequest req;
    req.init = InitMethod::Tutte;
    req.solver = s.name;
    req.solver_options.max_iterations = 1;
    req.solver_options.keep_trace = false;
    req.solver_options.backend_options = s.options;
    try {
      run_param(oct, req);
    } catch (const std::invalid_argument& e) {
      throw DeclarationError(d.path + ": solver " + s.label + ": " + e.what());
    }
  }
}

struct PreparedMesh {
  LoadedMesh lm;
  double time_load_s = 0;
  json lod;  ///< level-of-detail record (null when not decimated)
};

PreparedMesh prepare_mesh(const Declaration& d, const MeshDecl& md) {
  PreparedMesh pm;
  const auto t0 = Clock::now();
  if (md.generated()) {
    try {
      pm.lm = generate_mesh(md.file);
    } catch (const InputError& e) {
      throw DeclarationError(d.path + ": mesh " + e.what());
    }
  } else {
    const fs::path p = d.data_dir / md.file;
    if (!fs::exists(p)) throw DeclarationError(d.path + ": mesh " + md.file + " not found in " + d.data_dir.string());
    try {
      pm.lm = load_and_check_mesh(p.string());
    } catch (const InputError& e) {
      throw DeclarationError(d.path + ": mesh " + md.file + ": " + e.what());
    }
  }
  if (md.target_vertices > 0) {
    DecimateOptions o;
    o.target_vertices = md.target_vertices;
    const int from_v = pm.lm.mesh.num_vertices(), from_f = pm.lm.mesh.num_faces();
    DecimateResult r;
    try {
      r = decimate_to_vertices(pm.lm.mesh, o);
    } catch (const InputError& e) {
      throw DeclarationError(d.path + ": mesh " + md.spec() + ": " + e.what());
    }
    pm.lm.mesh = r.mesh;
    check_mesh_or_throw(pm.lm.mesh, md.spec(), &pm.lm.topology, &pm.lm.reoriented_faces);
    pm.lod = {{"source", md.file},           {"source_vertices", from_v},
              {"source_faces", from_f},      {"target_vertices", md.target_vertices},
              {"vertices", r.mesh.num_vertices()}, {"faces", r.mesh.num_faces()},
              {"genus", r.topology.genus},   {"collapses", r.collapses},
              {"guard_relaxations", r.guard_relaxations},
              {"method", "OpenMesh DecimaterT: ModQuadricT + ModNormalFlippingT + ModAspectRatioT"}};
  }
  pm.time_load_s = seconds_since(t0);
  return pm;
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

/// The file at path is a run record (merge can read it) of the run key. False, with why, if not.
bool usable_record(const fs::path& path, const std::string& key, std::string& why);

int run_declaration(int argc, char** argv) {
  std::string file, out = std::string(SM_SOURCE_DIR) + "/results/experiments";
  int shard_i = 0, shard_n = 1;
  double time_limit = -1;
  bool skip_existing = false, list = false, check = false;
  std::vector<std::string> only;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage_error(arg + " expects a value");
      return argv[++i];
    };
    if (arg == "-h" || arg == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (arg == "--shard") {
      const std::string v = value();
      const auto slash = v.find('/');
      try {
        if (slash == std::string::npos) throw std::invalid_argument(v);
        size_t p1 = 0, p2 = 0;
        shard_i = std::stoi(v.substr(0, slash), &p1);
        shard_n = std::stoi(v.substr(slash + 1), &p2);
        if (p1 != slash || p2 != v.size() - slash - 1) throw std::invalid_argument(v);
      } catch (const std::exception&) {
        usage_error("--shard expects I/N, got '" + v + "'");
      }
      if (shard_n < 1 || shard_i < 0 || shard_i >= shard_n) usage_error("--shard I/N needs 0 <= I < N");
    } else if (arg == "--out") {
      out = value();
    } else if (arg == "--time-limit") {
      const std::string v = value();
      try {
        time_limit = parse_number_arg("--time-limit", v, 0, kMaxSeconds);  // finite: not inf
      } catch (const std::invalid_argument& e) {
        usage_error(e.what());
      }
    } else if (arg == "--only") {
      only.push_back(value());
    } else if (arg == "--skip-existing") {
      skip_existing = true;
    } else if (arg == "--list") {
      list = true;
    } else if (arg == "--check") {
      check = true;
    } else if (arg.size() > 1 && arg[0] == '-') {
      usage_error("unknown option " + arg);
    } else if (file.empty()) {
      file = arg;
    } else {
      usage_error("more than one declaration given");
    }
  }
  if (file.empty()) usage_error("no declaration FILE.json given");

  Declaration d;
  std::vector<RunSpec> mine;
  std::map<size_t, PreparedMesh> meshes;
  try {
    d = read_declaration(file);
    const std::vector<RunSpec> all = build_matrix(d);
    for (const std::string& k : only)
      if (std::none_of(all.begin(), all.end(), [&](const RunSpec& r) { return r.key == k; }))
        throw DeclarationError(file + ": --only " + k + ": no run of the matrix has this key (see --list)");
    for (const RunSpec& r : all)
      if (r.index % shard_n == shard_i &&
          (only.empty() || std::find(only.begin(), only.end(), r.key) != only.end()))
        mine.push_back(r);
    if (list) {
      for (const RunSpec& r : mine) std::cout << r.index << " " << r.key << "\n";
      return 0;
    }
    const bool needs_files =
        std::any_of(d.meshes.begin(), d.meshes.end(), [](const MeshDecl& m) { return !m.generated(); });
    if (needs_files && !fs::is_directory(d.data_dir))
      throw MissingData(file + ": the data folder " + d.data_dir.string() +
                        " does not exist (set data_dir, or fetch the shared meshes)");
    probe_solver_options(d);
    // Every mesh is checked (and decimated) before anything runs or is written; with --only (a
    // workflow's job per run) only the meshes of the chosen runs (--check: all of them).
    for (size_t m = 0; m < d.meshes.size(); ++m) {
      const bool used = std::any_of(mine.begin(), mine.end(), [&](const RunSpec& r) { return r.mesh == m; });
      if (!used && !only.empty() && !check) continue;
      PreparedMesh pm = prepare_mesh(d, d.meshes[m]);
      if (used) meshes.emplace(m, std::move(pm));
    }
  } catch (const MissingData& e) {
    std::cerr << "sm_experiment: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "sm_experiment: " << e.what() << "\n";
    return 2;
  }
  if (check) {
    std::cout << file << ": " << mine.size() << " run(s), every mesh loaded and checked\n";
    return 0;
  }
  const double limit = time_limit >= 0 ? time_limit : d.time_limit_s;
  const fs::path dir = fs::path(out) / d.name;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) {
    std::cerr << "sm_experiment: cannot create " << dir.string() << "\n";
    return 4;
  }
  const char* omp_wait = std::getenv("OMP_WAIT_POLICY");
  const char* omp_threads = std::getenv("OMP_NUM_THREADS");
  const json env = {{"OMP_WAIT_POLICY", omp_wait ? omp_wait : ""}, {"OMP_NUM_THREADS", omp_threads ? omp_threads : ""}};
  const int total = static_cast<int>(build_matrix(d).size());
  int done = 0;
  for (const RunSpec& rs : mine) {
    const fs::path rec_path = dir / (rs.key + ".json");
    if (skip_existing && fs::exists(rec_path)) {
      // Only a record of this run counts as done: a file cut short by a crash, or anything else
      // under the name, would otherwise leave the run missing from every merge.
      std::string why;
      if (usable_record(rec_path, rs.key, why)) {
        std::cerr << "sm_experiment: [" << rs.index << "] " << rs.key << ": record exists, skipped\n";
        continue;
      }
      std::cerr << "sm_experiment: [" << rs.index << "] " << rs.key << ": " << rec_path.string()
                << " is not a usable run record (" << why << "): run again\n";
    }
    const PreparedMesh& pm = meshes.at(rs.mesh);
    const MeshDecl& md = d.meshes[rs.mesh];
    const ParamRequest req = make_request(d, rs, limit);
    const std::string load_before = load_average();
    ParamRun run;
    try {
      run = run_param(pm.lm.mesh, req);
    } catch (const std::exception& e) {  // options were probed; anything here is unexpected
      std::cerr << "sm_experiment: [" << rs.index << "] " << rs.key << ": " << e.what() << "\n";
      return 2;
    }
    json rec = param_stats(pm.lm, md.spec(), req, run, pm.time_load_s);
    rec.erase("trace");
    rec.erase("trace_columns");
    rec["experiment"] = d.name;
    rec["declaration"] = file;
    rec["run_key"] = rs.key;
    rec["run_index"] = rs.index;
    rec["matrix_size"] = total;
    rec["shard"] = std::to_string(shard_i) + "/" + std::to_string(shard_n);
    rec["model"] = md.model;
    rec["mesh"] = md.spec();
    rec["solver_label"] = d.solvers[rs.solver].label;
    rec["repeat"] = rs.repeat;
    rec["repeats"] = d.repeats;
    rec["time_limit_s"] = limit;
    rec["lod"] = pm.lod;
    const std::string init_name = to_string(rs.init);
    rec["paper"] = md.paper.contains(init_name) ? md.paper.at(init_name) : json(nullptr);
    rec["env"] = env;
    rec["load_average_before"] = load_before;
    rec["load_average_after"] = load_average();
    try {
      write_json_file(rec_path.string(), rec);
    } catch (const std::exception& e) {
      std::cerr << "sm_experiment: " << e.what() << "\n";
      return 4;
    }
    ++done;
    std::cerr << "sm_experiment: [" << rs.index << "/" << total << "] " << rs.key << ": |V|=" << pm.lm.mesh.num_vertices()
              << " " << to_string(run.solve.status) << ", " << run.solve.iterations << " it, "
              << fmt("%.3f", run.time_total_s) << " s, valid " << (run.valid ? "yes" : "NO") << ", load "
              << load_before << "\n";
  }
  std::cerr << "sm_experiment: " << d.name << ": " << done << " run(s) written to " << dir.string() << "\n";
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Merge

struct Row {
  std::string experiment, model, mesh, init, solver, constraints, status, end_state, run_key, load;
  int run_index = 0, repeat = 0, V = 0, F = 0, C = 0, iterations = 0, init_iterations = 0;
  double time_s = 0, time_init_s = 0, time_solve_s = 0, objective = 0, min_det = 0;
  bool valid = false, succeeded = false;
  bool folded_start = false;  ///< solved from a start that is not a valid map (allow_invalid_start)
  double paper_iterations = NAN, paper_time_s = NAN;
};

Row to_row(const json& r) {
  Row w;
  w.experiment = r.at("experiment").get<std::string>();
  w.model = r.at("model").get<std::string>();
  w.mesh = r.at("mesh").get<std::string>();
  w.init = r.at("init_requested").get<std::string>();
  w.solver = r.at("solver_label").get<std::string>();
  w.constraints = r.at("constraint_mode").get<std::string>();
  w.status = r.at("status").get<std::string>();
  w.end_state = r.at("end_state").get<std::string>();
  w.run_key = r.at("run_key").get<std::string>();
  w.load = r.value("load_average_before", "");
  w.run_index = r.at("run_index").get<int>();
  w.repeat = r.value("repeat", 0);
  w.V = r.at("vertices").get<int>();
  w.F = r.at("faces").get<int>();
  w.C = r.at("constraints").get<int>();
  w.iterations = r.at("iterations").get<int>();
  w.init_iterations = r.at("init_iterations").get<int>();
  w.time_s = r.at("time_total_s").get<double>();
  w.time_init_s = r.at("time_init_s").get<double>();
  w.time_solve_s = r.at("time_solve_s").get<double>();
  w.objective = r.at("objective").get<double>();
  w.min_det = r.at("min_det").get<double>();
  w.valid = r.at("valid").get<bool>();
  w.succeeded = r.at("succeeded").get<bool>();
  w.folded_start = r.value("started_from_invalid", false);
  if (r.contains("paper") && r.at("paper").is_object()) {
    const json& p = r.at("paper");
    if (p.contains("iterations")) w.paper_iterations = p.at("iterations").get<double>();
    if (p.contains("time_s")) w.paper_time_s = p.at("time_s").get<double>();
  }
  return w;
}

std::string num(double v, const char* f = "%.4g") { return std::isfinite(v) ? fmt(f, v) : ""; }

bool usable_record(const fs::path& path, const std::string& key, std::string& why) {
  try {
    const json r = parse_json_text(read_text(path.string()), path.string());
    to_row(r);
    if (r.at("run_key") != key) {
      why = "its run_key is " + r.at("run_key").dump();
      return false;
    }
    return true;
  } catch (const std::exception& e) {
    why = e.what();
    const std::string named = path.string() + ": ";  // the caller names the file
    if (why.compare(0, named.size(), named) == 0) why.erase(0, named.size());
    return false;
  }
}

/// A CSV field (RFC 4180): quoted, inner quotes doubled, when it holds a comma, a quote or a line
/// break (a model name "Fox, small" would otherwise be two fields and shift the row).
std::string csv_field(const std::string& v) {
  if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
  std::string q = "\"";
  for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

/// A gnuplot single-quoted string: a quote is doubled (backslashes are not escapes there), and a
/// line break, which would end the command, becomes a space. Every name in the script that comes
/// from the user or the records (paths, title, solver labels) goes through this.
std::string gp_string(const std::string& v) {
  std::string q = "'";
  for (char c : v) q += c == '\'' ? std::string("''") : (c == '\n' || c == '\r') ? std::string(" ") : std::string(1, c);
  return q + "'";
}

/// Runs gnuplot with args as its argv, without a shell (the paths are the user's: a shell would
/// run what they contain), and waits for it. Throws IOError when it cannot be run or fails.
void run_gnuplot(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>("gnuplot"));
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (const int err = posix_spawnp(&pid, "gnuplot", nullptr, nullptr, argv.data(), environ))
    throw IOError(std::string("gnuplot cannot be run: ") + std::strerror(err) + " (is gnuplot installed?)");
  int st = 0;
  while (waitpid(pid, &st, 0) < 0)
    if (errno != EINTR) throw IOError(std::string("waiting for gnuplot: ") + std::strerror(errno));
  if (WIFEXITED(st) && WEXITSTATUS(st) == 127) throw IOError("gnuplot cannot be run (is gnuplot installed?)");
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0)
    throw IOError("gnuplot failed (" +
                  (WIFEXITED(st) ? "exit status " + std::to_string(WEXITSTATUS(st))
                                 : "signal " + std::to_string(WIFSIGNALED(st) ? WTERMSIG(st) : 0)) +
                  ")");
}


/// Median-time row of a group of repeats.
const Row* median_row(std::vector<const Row*> g) {
  std::sort(g.begin(), g.end(), [](const Row* a, const Row* b) { return a->time_s < b->time_s; });
  return g[(g.size() - 1) / 2];
}

std::string flag(const Row& r) {
  if (!r.valid) return " INVALID";
  if (r.succeeded) return r.folded_start ? " from a folded start" : "";
  return " " + r.status + (r.folded_start ? " from a folded start" : "");
}

int merge(int argc, char** argv) {
  std::vector<std::string> dirs;
  std::string csv, md, plot, title = "sm_experiment merge", only_mode;
  bool fit = false;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage_error(arg + " expects a value");
      return argv[++i];
    };
    if (arg == "-h" || arg == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (arg == "--csv") csv = value();
    else if (arg == "--md") md = value();
    else if (arg == "--plot") plot = value();
    else if (arg == "--title") title = value();
    else if (arg == "--constraints") only_mode = value();
    else if (arg == "--fit") fit = true;
    else if (arg.size() > 1 && arg[0] == '-') usage_error("unknown option " + arg);
    else dirs.push_back(arg);
  }
  if (dirs.empty()) usage_error("merge needs at least one DIR");
  if (csv.empty() && md.empty() && plot.empty()) usage_error("merge needs --csv, --md or --plot");
  if (!only_mode.empty()) {
    try {
      parse_constraints(only_mode);
    } catch (const std::invalid_argument& e) {
      usage_error(std::string("--constraints: ") + e.what());
    }
  }

  // Every output is checked before anything is read: two outputs naming one file, or an output
  // that is an input, would overwrite what the run reads or writes, and a missing folder would
  // only show after all the work. The plot's data and script go beside the PNG.
  std::vector<std::pair<std::string, std::string>> outputs;  // (what, path)
  if (!csv.empty()) outputs.emplace_back("--csv", csv);
  if (!md.empty()) outputs.emplace_back("--md", md);
  if (!plot.empty()) {
    if (plot.find_first_of("\r\n") != std::string::npos)
      usage_error("--plot: a path with a line break cannot be given to gnuplot");
    outputs.emplace_back("--plot", plot);
    outputs.emplace_back("--plot's data", plot + ".dat");
    outputs.emplace_back("--plot's script", plot + ".gp");
  }
  for (size_t a = 0; a < outputs.size(); ++a) {
    for (size_t b = a + 1; b < outputs.size(); ++b)
      if (same_file(outputs[a].second, outputs[b].second))
        usage_error(outputs[a].first + " " + outputs[a].second + " and " + outputs[b].first + " " +
                    outputs[b].second + " are the same file");
    for (const std::string& d : dirs)
      if (same_file(outputs[a].second, d))
        usage_error(outputs[a].first + " " + outputs[a].second + " is the input folder " + d);
  }
  try {
    for (const auto& o : outputs) check_output_file(o.second);
  } catch (const IOError& e) {
    std::cerr << "sm_experiment: merge: " << e.what() << "\n";
    return 4;
  }

  std::vector<Row> rows;
  std::set<std::string> seen;
  int duplicates = 0;
  for (const std::string& d : dirs) {
    if (!fs::is_directory(d)) {
      std::cerr << "sm_experiment: merge: " << d << " is not a folder\n";
      return 2;
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(d))
      if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
    if (files.empty()) {  // a mistyped folder would otherwise give an empty table and exit 0
      std::cerr << "sm_experiment: merge: no run records in " << d << " (no *.json file under it)\n";
      return 2;
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& p : files) {
      for (const auto& o : outputs)
        if (same_file(o.second, p.string()))
          usage_error(o.first + " " + o.second + " is one of the records read (" + p.string() + ")");
      try {
        Row w = to_row(parse_json_text(read_text(p.string()), p.string()));
        if (!only_mode.empty() && w.constraints != only_mode) continue;
        if (!seen.insert(w.experiment + "/" + w.run_key).second) {
          ++duplicates;
          continue;
        }
        rows.push_back(std::move(w));
      } catch (const DeclarationError& e) {  // names the file already
        std::cerr << "sm_experiment: merge: " << e.what() << "\n";
        return 2;
      } catch (const std::exception& e) {
        std::cerr << "sm_experiment: merge: " << p.string() << ": not a run record: " << e.what() << "\n";
        return 2;
      }
    }
  }
  if (rows.empty()) {
    std::cerr << "sm_experiment: merge: no run records" << (only_mode.empty() ? "" : " with constraints " + only_mode)
              << " in";
    for (const auto& d : dirs) std::cerr << " " << d;
    std::cerr << "\n";
    return 2;
  }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
    return a.experiment != b.experiment ? a.experiment < b.experiment : a.run_index < b.run_index;
  });
  std::cerr << "sm_experiment: merge: " << rows.size() << " run(s)";
  if (duplicates) std::cerr << " (" << duplicates << " duplicate record(s) counted once)";
  std::cerr << "\n";

  auto ratio = [](double a, double b) { return (std::isfinite(a) && std::isfinite(b) && b > 0) ? a / b : NAN; };
  std::ostringstream csv_text;
  {
    std::ostringstream& o = csv_text;
    o << "model,init,solver,V,F,C,iterations,time_s,valid,constraints,status,end_state,objective,min_det,"
         "init_iterations,time_init_s,time_solve_s,paper_iterations,paper_time_s,iterations_ratio,time_ratio,"
         "repeat,load_average_before,experiment,mesh,run_key,started_from_invalid\n";
    auto q = csv_field;
    for (const Row& r : rows)
      o << q(r.model) << "," << q(r.init) << "," << q(r.solver) << "," << r.V << "," << r.F << "," << r.C << ","
        << r.iterations << "," << fmt("%.4f", r.time_s) << "," << (r.valid ? "yes" : "no") << "," << q(r.constraints)
        << "," << q(r.status) << "," << q(r.end_state) << "," << fmt("%.8g", r.objective) << ","
        << fmt("%.4g", r.min_det) << "," << r.init_iterations << "," << fmt("%.4f", r.time_init_s) << ","
        << fmt("%.4f", r.time_solve_s) << "," << num(r.paper_iterations, "%.0f") << "," << num(r.paper_time_s, "%.1f")
        << "," << num(ratio(r.iterations, r.paper_iterations), "%.3f") << ","
        << num(ratio(r.time_s, r.paper_time_s), "%.4f") << "," << r.repeat << "," << q(r.load) << ","
        << q(r.experiment) << "," << q(r.mesh) << "," << q(r.run_key) << "," << (r.folded_start ? "yes" : "no") << "\n";
  }

  // From here on the names are Markdown table cells (and plot titles, where a solver label from
  // sm_experiment never holds either): a '|' would split the cell, a line break end the row.
  auto md_cell = [](std::string& v) {
    std::string e;
    for (char c : v)
      e += c == '|' ? std::string("\\|") : (c == '\n' || c == '\r') ? std::string(" ") : std::string(1, c);
    v = e;
  };
  for (Row& r : rows)
    for (std::string* v : {&r.model, &r.init, &r.solver, &r.constraints, &r.status, &r.load}) md_cell(*v);

  // Groups of repeats: (model, init, solver, constraints) -> rows.
  using Cell = std::tuple<std::string, std::string, std::string, std::string>;
  std::map<Cell, std::vector<const Row*>> cells;
  std::vector<Cell> cell_order;
  std::vector<std::string> models, solvers, inits, modes;
  auto add_unique = [](std::vector<std::string>& v, const std::string& s) {
    if (std::find(v.begin(), v.end(), s) == v.end()) v.push_back(s);
  };
  for (const Row& r : rows) {
    const Cell c{r.model, r.init, r.solver, r.constraints};
    if (!cells.count(c)) cell_order.push_back(c);
    cells[c].push_back(&r);
    add_unique(models, r.model), add_unique(solvers, r.solver), add_unique(inits, r.init);
    add_unique(modes, r.constraints);
  }
  auto cell = [&](const std::string& m, const std::string& i, const std::string& s, const std::string& c) -> const Row* {
    auto it = cells.find(Cell{m, i, s, c});
    return it == cells.end() ? nullptr : median_row(it->second);
  };

  std::ostringstream o;
  o << "# " << title << "\n\n";
  o << "Produced by `sm_experiment merge";
  for (const auto& d : dirs) o << " " << d;
  o << "`: " << rows.size() << " run(s). time_s = initial map + solve (as the paper's 'total time'); "
    << "status other than converged/not_run is shown after the number; `valid` is the exact certificate "
       "of the returned map. Ratios are ours / paper's.";
  if (std::any_of(rows.begin(), rows.end(), [](const Row& r) { return r.folded_start; }))
    o << " A status marked \"(folded start)\" (\"from a folded start\" in the tables below) is of a solve started "
         "from a map that is not valid (some det < 0), "
         "which only a back-end that accepts such a start was given (`allow_invalid_start` in the declaration, "
         "`param --allow-invalid-start`); its end is certified like any other.";
  o << "\n\n";
  o << "## Runs\n\n| model | init | solver | constraints | V | F | C | iterations | time_s | valid | status | objective | "
       "min_det | paper it | paper s | it ratio | time ratio | load |\n"
       "|---|---|---|---|---:|---:|---:|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---|\n";
  for (const Row& r : rows)
    o << "| " << r.model << " | " << r.init << " | " << r.solver << " | " << r.constraints << " | " << r.V << " | "
      << r.F << " | " << r.C << " | " << r.iterations << " | " << fmt("%.3f", r.time_s) << " | "
      << (r.valid ? "yes" : "NO") << " | " << r.status << (r.folded_start ? " (folded start)" : "") << " | "
      << fmt("%.6g", r.objective) << " | "
      << fmt("%.3g", r.min_det) << " | " << num(r.paper_iterations, "%.0f") << " | " << num(r.paper_time_s, "%.1f")
      << " | " << num(ratio(r.iterations, r.paper_iterations), "%.2f") << " | "
      << num(ratio(r.time_s, r.paper_time_s), "%.4f") << " | " << r.load << " |\n";

  // Laplacian vs barycentric start.
  if (std::count(inits.begin(), inits.end(), "laplace") && std::count(inits.begin(), inits.end(), "barycentric")) {
    o << "\n## Laplacian vs barycentric start (barycentric / laplace)\n\n"
         "| model | V | solver | constraints | iterations lap / bar | ratio | time lap / bar s | ratio | paper it ratio "
         "| paper time ratio |\n|---|---:|---|---|---|---:|---|---:|---:|---:|\n";
    for (const auto& m : models)
      for (const auto& s : solvers)
        for (const auto& c : modes) {
          const Row* l = cell(m, "laplace", s, c);
          const Row* b = cell(m, "barycentric", s, c);
          if (!l || !b) continue;
          const bool both = l->succeeded && b->succeeded;  // a ratio with a stopped run means nothing
          o << "| " << m << " | " << l->V << " | " << s << " | " << c << " | " << l->iterations << flag(*l) << " / "
            << b->iterations << flag(*b) << " | " << (both ? num(ratio(b->iterations, l->iterations), "%.2f") : "")
            << " | " << fmt("%.3f", l->time_s) << " / " << fmt("%.3f", b->time_s) << " | "
            << (both ? num(ratio(b->time_s, l->time_s), "%.2f") : "") << " | "
            << num(ratio(b->paper_iterations, l->paper_iterations), "%.2f") << " | "
            << num(ratio(b->paper_time_s, l->paper_time_s), "%.2f") << " |\n";
        }
  }
  // The paper's triplicated constraint rows vs one per face.
  if (std::count(modes.begin(), modes.end(), "paper") && std::count(modes.begin(), modes.end(), "per-face")) {
    o << "\n## Constraints: paper (3 rows per face) vs per-face (paper / per-face)\n\n"
         "| model | V | init | solver | C per-face / paper | iterations per-face / paper | time per-face / paper s | "
         "time ratio | objective per-face / paper |\n|---|---:|---|---|---|---|---|---:|---|\n";
    for (const auto& m : models)
      for (const auto& i : inits)
        for (const auto& s : solvers) {
          const Row* pf = cell(m, i, s, "per-face");
          const Row* pp = cell(m, i, s, "paper");
          if (!pf || !pp) continue;
          o << "| " << m << " | " << pf->V << " | " << i << " | " << s << " | " << pf->C << " / " << pp->C << " | "
            << pf->iterations << flag(*pf) << " / " << pp->iterations << flag(*pp) << " | " << fmt("%.3f", pf->time_s)
            << " / " << fmt("%.3f", pp->time_s) << " | "
            << (pf->succeeded && pp->succeeded ? num(ratio(pp->time_s, pf->time_s), "%.2f")
                                               : (pf->valid && pp->valid ? std::string(">") + num(ratio(pp->time_s, pf->time_s), "%.2f") : ""))
            << " | "
            << fmt("%.6g", pf->objective) << " / " << fmt("%.6g", pp->objective) << " |\n";
        }
  }
  // Every back-end against ipopt on the same (model, init, constraints).
  if (std::count(solvers.begin(), solvers.end(), "ipopt") && solvers.size() > 1) {
    o << "\n## Back-ends against ipopt\n\nEach cell: time_s (iterations and status; xS = ipopt's time / this time, "
         "given when both converged, >xS when only ipopt stopped at its limit; objective - ipopt's objective, when both "
         "maps are valid). nlopt's iterations are objective evaluations.\n\n| model | V | init | constraints |";
    for (const auto& s : solvers) o << " " << s << " |";
    o << "\n|---|---:|---|---|";
    for (size_t k = 0; k < solvers.size(); ++k) o << "---|";
    o << "\n";
    for (const auto& m : models)
      for (const auto& i : inits)
        for (const auto& c : modes) {
          const Row* ip = cell(m, i, "ipopt", c);
          if (!ip) continue;
          o << "| " << m << " | " << ip->V << " | " << i << " | " << c << " |";
          for (const auto& s : solvers) {
            const Row* r = cell(m, i, s, c);
            if (!r) {
              o << " |";
              continue;
            }
            o << " " << fmt("%.3f", r->time_s) << " (" << r->iterations << flag(*r);
            if (s != "ipopt" && r->valid && ip->valid) {
              // ipopt stopped: its time is a lower bound, so the speed-up is one too.
              const bool lower = !ip->succeeded && r->succeeded;
              if (s != "none" && ((ip->succeeded && r->succeeded) || lower))  // none optimises nothing
                o << "; " << (lower ? ">" : "") << "x" << num(ratio(ip->time_s, r->time_s), "%.3g");
              o << "; " << fmt("%+.3g", r->objective - ip->objective);
            }
            o << ") |";
          }
          o << "\n";
        }
  }
  if (fit) {
    o << "\n## Scaling against |V| (log-log least squares over converged runs)\n\n"
         "time_s ~ c |V|^b_t, iterations ~ c |V|^b_i (median run of each model). Runs that did not converge (time "
         "or iteration limit, failure, invalid) are left out of the fit (their times are censored) and listed, as are "
         "runs that stopped at the start with 0 iterations.\n\n"
         "| solver | init | constraints | n | |V| range | b_t (time) | r^2 | b_i (iterations) | r^2 | left out |\n"
         "|---|---|---|---:|---|---:|---:|---:|---:|---|\n";
    for (const auto& s : solvers)
      for (const auto& i : inits)
        for (const auto& c : modes) {
          std::vector<double> lv, lt, li;
          std::vector<std::string> out;
          int vmin = 1 << 30, vmax = 0;
          for (const Cell& k : cell_order) {
            if (std::get<1>(k) != i || std::get<2>(k) != s || std::get<3>(k) != c) continue;
            const Row* r = median_row(cells[k]);
            if (!r->succeeded || r->time_s <= 0) {
              out.push_back(r->model + " (" + (r->valid ? r->status : "invalid") + ")");
              continue;
            }
            if (s != "none" && r->iterations == 0) {  // "converged" at the start: no work was measured
              out.push_back(r->model + " (" + r->status + ", 0 iterations)");
              continue;
            }
            lv.push_back(std::log(static_cast<double>(r->V)));
            lt.push_back(std::log(r->time_s));
            li.push_back(std::log(std::max(1, r->iterations)));
            vmin = std::min(vmin, r->V), vmax = std::max(vmax, r->V);
          }
          if (lv.empty() && out.empty()) continue;
          const LineFit ft = fit_line(lv, lt), fi = s == "none" ? LineFit{} : fit_line(lv, li);  // none: no iterations
          std::string left;
          for (const auto& x : out) left += (left.empty() ? "" : ", ") + x;
          o << "| " << s << " | " << i << " | " << c << " | " << ft.n << " | "
            << (ft.n ? std::to_string(vmin) + "-" + std::to_string(vmax) : "") << " | " << num(ft.slope, "%.2f")
            << " | " << num(ft.r2, "%.2f") << " | " << num(fi.slope, "%.2f") << " | " << num(fi.r2, "%.2f") << " | "
            << left << " |\n";
        }
  }
  // The plot: data beside the PNG (one block per solver: converged, then stopped), and a script
  // that draws it again on its own (`gnuplot OUT.png.gp`).
  std::ostringstream dat_text, gp_text;
  if (!plot.empty()) {
    std::ostringstream& d = dat_text;
    int block = 0;
    std::ostringstream plots;
    const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};
    for (size_t k = 0; k < solvers.size(); ++k) {
      for (int conv = 1; conv >= 0; --conv) {
        d << "# " << solvers[k] << (conv ? " converged" : " not converged") << "\n";
        int n = 0;
        for (const Cell& c : cell_order) {
          if (std::get<2>(c) != solvers[k]) continue;
          const Row* r = median_row(cells[c]);
          // Invalid ends (e.g. a start that did not unfold) have no meaningful time: not drawn.
          if (!r->valid || r->succeeded != static_cast<bool>(conv) || r->time_s <= 0) continue;
          d << r->V << " " << r->time_s << "\n";
          ++n;
        }
        if (n == 0) d << "nan nan\n";
        d << "\n\n";
        if (n == 0) {  // no legend entry for an empty series
          ++block;
          continue;
        }
        plots << (plots.tellp() > 0 ? ", " : "") << "sm_data index " << block << " using 1:2 with points pt "
              << (conv ? 7 : 6) << " ps 1.2 lc rgb '" << colours[k % 8] << "' title "
              << gp_string(solvers[k] + (conv ? "" : " (stopped at a limit; valid map)"));
        ++block;
      }
    }
    if (plots.tellp() <= 0) {  // gnuplot would fail on an empty plot command
      std::cerr << "sm_experiment: merge: --plot " << plot << ": no run with a valid map and a time to draw\n";
      return 2;
    }
    // sm_output and sm_data are set on gnuplot's command line when merge draws (temporary names,
    // moved into place after it succeeded); run alone, the script uses the files' own names.
    gp_text << "set terminal pngcairo size 1250,700 font ',11' noenhanced\n"
            << "if (!exists('sm_output')) sm_output = " << gp_string(plot) << "\n"
            << "if (!exists('sm_data')) sm_data = " << gp_string(plot + ".dat") << "\n"
            << "set output sm_output\nset logscale xy\n"
            << "set xlabel '|V|'\nset ylabel 'time (init + solve) [s]'\nset key outside right top\nset grid\n"
            << "set title " << gp_string(title) << "\nplot " << plots.str() << "\n";
  }

  // Everything is computed: now each output is written to a temporary name beside it and all are
  // moved into place only once all are written and gnuplot has drawn, so that a failure leaves
  // every existing output as it was and no partial file behind.
  std::vector<std::pair<std::string, std::string>> staged;  // (temporary, final)
  const std::string part = ".part" + std::to_string(::getpid());
  auto stage = [&](const std::string& path, const std::string& text) {
    staged.emplace_back(path + part, path);
    write_text_file(path + part, text);
  };
  try {
    if (!csv.empty()) stage(csv, csv_text.str());
    if (!md.empty()) stage(md, o.str());
    if (!plot.empty()) {
      stage(plot + ".dat", dat_text.str());
      stage(plot + ".gp", gp_text.str());
      staged.emplace_back(plot + part, plot);
      // Its own argv elements, no shell; the names as gnuplot strings.
      // (a relative script name starting with '-' would be read as an option: "./" in front)
      const std::string script = plot + ".gp" + part;
      run_gnuplot({"-e", "sm_output = " + gp_string(plot + part), "-e", "sm_data = " + gp_string(plot + ".dat" + part),
                   fs::path(script).is_absolute() ? script : "./" + script});
      std::error_code ec;
      if (!fs::is_regular_file(plot + part, ec) || fs::file_size(plot + part, ec) == 0)
        throw IOError(plot + ": gnuplot wrote no PNG");
    }
    for (const auto& [tmp, path] : staged) move_into_place(tmp, path);
  } catch (const std::exception& e) {
    for (const auto& st : staged) {
      std::error_code ec;
      fs::remove(st.first, ec);
    }
    std::cerr << "sm_experiment: merge: " << e.what() << "\n";
    return 4;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "merge") return merge(argc, argv);
  if (argc >= 2 && std::string(argv[1]) == "pairs") return run_feature_pairs(argc, argv);
  if (argc >= 2 && std::string(argv[1]) == "merge-pairs") return merge_feature_pairs(argc, argv);
  return run_declaration(argc, argv);
}
