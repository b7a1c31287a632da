#pragma once
// The parameterization pipeline shared by the command line and the experiments: initial map,
// the common problem, a back-end, the certificate, and the run record (stats JSON).
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "atomic_file.hpp"  // write_text_file: the run records' writers use it with write_json_file
#include "distortion.hpp"
#include "init_maps.hpp"
#include "solver.hpp"
#include "topology.hpp"

namespace sm {

struct ParamRequest {
  InitMethod init = InitMethod::Auto;
  std::string solver = "newton";  // the fastest certified back-end; "ipopt" is the reference
  ConstraintMode constraints = ConstraintMode::PerFace;
  double eps_fraction = kDefaultEpsFraction;
  InitOptions init_options;
  SolverOptions solver_options;
  /// A start map given by the caller (#V x 3; empty: compute one with init). Used as it is; a
  /// start that is not certified valid is reported as InvalidStart like a failed initial map.
  Points start;
  std::string start_source;  ///< where start came from (for messages and the stats record)
  /// A start the caller computed with init (e.g. once for several runs that must all solve from
  /// one map: sm_experiment's shared_start, bench_newton): taken as the initial map as it is
  /// (method, message, certificate, attempts; --init auto does not walk on to the next start), its
  /// time_s counted in time_init_s and time_total_s. Ignored when start is given.
  std::shared_ptr<const InitResult> computed_start;
  /// Solve from the start even when it is not a valid map (`--allow-invalid-start`): only for a
  /// back-end whose info says accepts_invalid_start (ipopt), else the request is refused
  /// (std::invalid_argument, before any work). The end is certified as always: an invalid end is
  /// never a valid map.
  bool allow_invalid_start = false;
  /// The objective (`--objective`): the paper's eq. 8 (default) or the distortion energy of the
  /// map (SphereProblem::set_distortion_objective, the mesh's vertex positions as the rest shape)
  /// with objective_lambda x the paper's term. Only for a back-end whose info says
  /// distortion_objective, else the request is refused (std::invalid_argument, before any work).
  ObjectiveKind objective = ObjectiveKind::Paper;
  double objective_lambda = kDefaultDistortionLambda;
};

/// --objective distortion with --init auto: meshes with at least this many vertices start from the
/// multilevel start whose levels solve the distortion objective (measured: results/objective).
constexpr int kDistortionMultilevelVertices = 3000;

/// A solve from a start that --init auto then left because the back-end could not leave it
/// (stuck_at_start); the map itself is not kept.
struct StartTry {
  InitMethod method = InitMethod::Auto;
  SolverSummary solve;
  std::string why;  ///< stuck_at_start's reason
};

struct ParamRun {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< area centroid used for eq. 7
  Points target;                                     ///< v^0
  InitResult init;
  SolverSummary solve;
  /// --init auto: the solves from starts that were left (the back-end could not leave them), in
  /// order; solve is the one from init, the start that was kept.
  std::vector<StartTry> left_starts;
  /// The solve started from a map that is not valid (allow_invalid_start).
  bool started_from_invalid = false;
  int constraints = 0;  ///< |C| as the paper counts it
  double eps = 0;       ///< raw det bound
  double time_init_s = 0, time_solve_s = 0, time_total_s = 0;
  bool valid = false;   ///< the returned map (solve.X) is certified valid
  /// The map's smallest det is at least half the requested bound eps (a solver's tolerance on
  /// det >= eps is far smaller; a back-end that could not lift a thin start's faces to eps ends
  /// below it, e.g. newton's newton_converged_lowered_eps). Always true when no solve was run.
  bool meets_eps() const;
  /// Requested work done: a certified map that meets eps and a converged (or not requested) solve
  /// that ended at its own valid point.
  bool succeeded() const;
};

/// Why a solve did not leave its start: it failed (Failed, Infeasible or InvalidStart) before any
/// valid iterate better than the start (no step taken, the start returned, or an objective not
/// below the start's). Empty when it left it, or stopped for another reason (converged, a limit).
std::string stuck_at_start(const SolverSummary& s);

/// The initial-map options run_param computes its starts with (request.init_options with the
/// request's eps fraction and objective for the multilevel levels).
InitOptions start_options(const ParamRequest& request);

/// Runs init + solve + certificate on a checked, outward-oriented mesh. With --init auto a start
/// the back-end cannot leave (stuck_at_start) is left for the next start in the auto order
/// (sm::AutoStarts: laplace, tutte, multilevel), each recorded in left_starts and in the init
/// attempts. Throws std::invalid_argument for an unknown back-end or a bad back-end option.
ParamRun run_param(const TriMesh& mesh, const ParamRequest& request);
/// The same with a given back-end (tests: one that cannot leave a start).
ParamRun run_param(const TriMesh& mesh, const ParamRequest& request, Backend& backend);

/// The checks run_param makes before any work: back-end options (Backend::validate) and
/// allow_invalid_start against the back-end's capability. Throws std::invalid_argument.
void check_param_request(Backend& backend, const ParamRequest& request);

/// What to do about a map written below the requested eps (!run.meets_eps()), for the message:
/// a smaller `--eps X` only where the mesh's face sizes explain the shortfall (its smallest face
/// is below eps_fraction of the mean face's area, and the map's smallest det is within 1e-3 of
/// that share); otherwise the start or the solve is the cause (a back-end that could not move from
/// a start at rounding level: another start or back-end, never an eps at rounding level).
/// init_requested and solver as the request named them.
std::string below_eps_advice(const ParamRun& run, const TriMesh& mesh, double eps_fraction, InitMethod init_requested,
                             const std::string& solver);

/// The stats record of a run (see README, "Stats record").
nlohmann::json param_stats(const LoadedMesh& input, const std::string& input_path, const ParamRequest& request,
                           const ParamRun& run, double time_load_s);

/// A map's distortion as JSON (the `distortion` object of the stats records; see distortion.hpp).
nlohmann::json distortion_json(const MapDistortion& d);

/// A certificate as JSON (the `certificate` object of the stats records).
nlohmann::json certificate_json(const Certificate& c);

/// Machine and revision identity recorded with every result.
nlohmann::json run_identity();

/// write_text_file of the JSON (2-space indent; invalid UTF-8 replaced). Throws IOError.
void write_json_file(const std::string& path, const nlohmann::json& j);

/// Checks, before any work, that path can be an output file: its directory exists and is
/// writable, and path is not a directory. Throws IOError naming path and the problem.
void check_output_file(const std::string& path);

/// Two paths naming one file (the same path once resolved, or links to one existing file).
bool same_file(const std::string& a, const std::string& b);

}  // namespace sm
