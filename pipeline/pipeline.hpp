#pragma once
// The parameterization pipeline shared by the command line and the experiments: initial map,
// the common problem, a back-end, the certificate, and the run record (stats JSON).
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
};

struct ParamRun {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< area centroid used for eq. 7
  Points target;                                     ///< v^0
  InitResult init;
  SolverSummary solve;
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

/// Runs init + solve + certificate on a checked, outward-oriented mesh. Throws
/// std::invalid_argument for an unknown back-end or a bad back-end option.
ParamRun run_param(const TriMesh& mesh, const ParamRequest& request);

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
