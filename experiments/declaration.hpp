#pragma once
// sm_experiment's declarations: a matrix of parameterization runs read from a JSON file
// (experiments/tables/*.json), the runs it expands to, and the meshes they run on.
//
// A declaration names the matrix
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
//                (sm::decimate_to_vertices, OpenMesh's Decimater) to a level of detail of that size;
//                with "loop": K (0..4) it is then Loop-subdivided K times (sm::loop_subdivide, about
//                4^K x the vertices, the same shape): a scaling series of one shape
//   inits        laplace | barycentric | tutte | auto
//   solvers      each a back-end name (see `spheremorph solvers`) or {"name": B, "label": L,
//                "options": {KEY: VALUE}, "allow_invalid_start": true, "time_limit_s": S} (back-end
//                options, e.g. nlopt's algorithm; allow_invalid_start: solve from a start that is not
//                a valid map, as `param --allow-invalid-start`, only for a back-end that
//                accepts_invalid_start; it does not change the label: a valid start is solved the
//                same either way; time_limit_s: this solver's limit instead of the declaration's)
//   constraints  per-face | paper (default ["per-face"])
//   repeats      runs of each cell (default 1)
//   time_limit_s per-run solver wall-clock limit (default 0: none; --time-limit overrides it and
//                every solver's own)
//   max_iterations  solver iteration limit (default: the library's)
//   objective    paper | distortion (default paper; as `param --objective`, only for solvers that
//                solve it: distortion_objective)
//   shared_start true: the start of each mesh and init is computed once and every solver, constraint
//                mode and repeat solves from that one map (as bench_newton: back-ends compared from
//                one start; auto does not walk on to its next start; the start's time is in each
//                record's time_init_s). Default false: every run computes its own (sm::run_param)
//   local_unfold true: the start is unfold_locally(the init's map) where that succeeds (the init's
//                map kept otherwise), as `bench_newton --local-unfold`; records say how in
//                "local_unfold" ("off" without it)
//
// Before anything runs the whole declaration is checked (one JSON object and nothing after it, no
// key twice in an object, fields and their types, integers where integers are meant, the paper's
// numbers as merge reads them, solver names and options, init and constraint names, that every
// mesh file exists and loads, that every level of detail is reached); a bad declaration is refused
// with a message naming the file and the field, and nothing is written.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "experiment_common.hpp"
#include "pipeline.hpp"

namespace sm::experiment {

using nlohmann::json;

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
  int loop = 0;             ///< > 0: then Loop-subdivide this many times (about 4^loop x |V|)
  std::string model;        ///< display name
  std::string key;          ///< file-name-safe id
  json paper = json::object();
  bool generated() const { return is_generated_spec(file); }
  std::string spec() const {
    return file + (target_vertices > 0 ? "@" + std::to_string(target_vertices) : "") +
           (loop > 0 ? "/loop" + std::to_string(loop) : "");
  }
};

struct SolverDecl {
  std::string name, label;
  std::vector<std::pair<std::string, std::string>> options;
  bool allow_invalid_start = false;
  double time_limit_s = -1;  ///< >= 0: this solver's per-run limit instead of the declaration's
};

struct Declaration {
  std::string path, name, description;
  std::filesystem::path data_dir;
  std::vector<MeshDecl> meshes;
  std::vector<InitMethod> inits;
  std::vector<SolverDecl> solvers;
  std::vector<ConstraintMode> constraints;
  int repeats = 1;
  double time_limit_s = 0;
  int max_iterations = -1;
  ObjectiveKind objective = ObjectiveKind::Paper;
  bool shared_start = false;  ///< one start per mesh and init for all its runs
  bool local_unfold = false;  ///< the start is unfold_locally(init's map)
};

struct RunSpec {
  int index = 0;
  size_t mesh = 0, solver = 0;
  InitMethod init = InitMethod::Laplace;
  ConstraintMode constraints = ConstraintMode::PerFace;
  int repeat = 0;
  std::string key;
};

struct PreparedMesh {
  LoadedMesh lm;
  double time_load_s = 0;
  json lod;   ///< level-of-detail record (null when not decimated)
  json loop;  ///< Loop subdivision record (null when not subdivided)
};

/// Options that cannot work together: the program prints the message and its usage (exit 1).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Finite per-run limits: a solver's clock cannot hold inf (or 1e300 s).
constexpr double kMaxSeconds = 1e9;

/// A mesh of file (a path, a file in data_dir, or gen:KIND:L), decimated to target_vertices (> 0)
/// and Loop-subdivided loop times, with the model name and key a declaration gives it.
MeshDecl make_mesh_decl(const std::string& file, int target_vertices = 0, int loop = 0);

/// The whole text of a file; throws DeclarationError "PATH: cannot be read".
std::string read_text(const std::string& path);
/// The whole text as one JSON value. Content after the value is an error (a stream read stops
/// after the value and ignored the rest), and so is a key given twice in one object (nlohmann keeps
/// the last silently, so a declaration naming a field twice would run with one of the two).
/// Throws DeclarationError "PATH: not JSON: ..." or "PATH: key 'K' appears twice in one object".
json parse_json_text(const std::string& text, const std::string& path);
/// "per-face" or "paper"; throws std::invalid_argument otherwise.
ConstraintMode parse_constraints(const std::string& s);
/// Reads and checks a declaration (every field, type and name; not the mesh files). Throws
/// DeclarationError naming the file and the field.
Declaration read_declaration(const std::string& path);
/// The runs of the matrix, meshes x constraint modes x solvers x inits x repeats in that order.
std::vector<RunSpec> build_matrix(const Declaration& d);
/// The request of one run. time_limit_s >= 0 (--time-limit) overrides the solver's and the
/// declaration's limit.
ParamRequest make_request(const Declaration& d, const RunSpec& rs, double time_limit_s);
/// Refuses (DeclarationError naming the solver) back-end options the solvers would refuse.
void probe_solver_options(const Declaration& d);
/// Loads (or generates) the mesh of md from data_dir and checks it; decimates it to its level of
/// detail and Loop-subdivides it. With an empty data_dir md.file is a path as given (sm_time_param,
/// bench_newton). Throws InputError naming the mesh.
PreparedMesh load_mesh(const std::filesystem::path& data_dir, const MeshDecl& md);
/// load_mesh of a declaration's mesh; throws DeclarationError "PATH: mesh ...".
PreparedMesh prepare_mesh(const Declaration& d, const MeshDecl& md);
/// "paper" or "distortion"; throws std::invalid_argument otherwise.
ObjectiveKind parse_objective(const std::string& s);
/// printf-style formatting of one number.
std::string fmt(const char* format, double v);

}  // namespace sm::experiment
