#include "pipeline.hpp"

#include <unistd.h>

#include <Eigen/Geometry>

#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

#include "errors.hpp"
#include "multilevel.hpp"
#include "revision.hpp"
#include "timing.hpp"

#ifndef SM_IPOPT_VERSION
#define SM_IPOPT_VERSION "none"
#endif

namespace sm {
namespace {
using Clock = std::chrono::steady_clock;

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      auto p = line.find(':');
      if (p != std::string::npos) return line.substr(p + 2);
    }
  return "unknown";
}

nlohmann::json init_json(const InitResult& r) {
  return {{"method", to_string(r.method)}, {"success", r.success},   {"iterations", r.iterations},
          {"time_s", r.time_s},            {"message", r.message},   {"certificate", certificate_json(r.certificate)},
          {"left_because", r.left_because}};
}

// The budget that ended a solve: {"kind": none|iterations|evaluations|time, "value", "option"}.
nlohmann::json limit_json(const SolverSummary& s) {
  nlohmann::json j = {{"kind", to_string(s.limit)}};
  if (s.limit != SolveLimit::None) j["value"] = s.limit_value, j["option"] = s.limit_option;
  return j;
}

// Typed per-phase figures: [{"name", "count", "time_s" (when measured), "figures": {...}}].
nlohmann::json phases_json(const SolverSummary& s) {
  nlohmann::json out = nlohmann::json::array();
  for (const SolvePhase& ph : s.phases) {
    nlohmann::json j = {{"name", ph.name}, {"count", ph.count}};
    if (ph.time_s >= 0) j["time_s"] = ph.time_s;
    nlohmann::json figures = nlohmann::json::object();
    for (const auto& [k, v] : ph.figures) figures[k] = v;
    j["figures"] = figures;
    out.push_back(j);
  }
  return out;
}

nlohmann::json solve_json(const SolverSummary& s) {
  return {{"status", to_string(s.status)},      {"solver_status", s.native_status},
          {"iterations", s.iterations},         {"time_s", s.time_s},
          {"initial_objective", s.initial_objective}, {"objective", s.final_objective},
          {"end_state", to_string(s.end_state)}, {"message", s.message},
          {"limit", limit_json(s)},             {"solver_version", s.backend_version}};
}
}  // namespace

nlohmann::json distortion_json(const MapDistortion& d) {
  return {{"conformal_mean", d.conformal_mean}, {"conformal_max", d.conformal_max},
          {"area_log_mean", d.area_log_mean},   {"area_log_max", d.area_log_max},
          {"stretch_l2", d.stretch_l2},         {"stretch_linf", d.stretch_linf},
          {"degenerate_faces", d.degenerate_faces}};
}

nlohmann::json certificate_json(const Certificate& c) {
  return {{"valid", c.valid},          {"orientation_ok", c.orientation_ok}, {"cover_ok", c.cover_ok},
          {"unit_ok", c.unit_ok},      {"flipped_faces", c.flipped_faces},   {"degenerate_faces", c.degenerate_faces},
          {"min_det", c.min_det},      {"min_det_face", c.min_det_face},     {"area_sum", c.area_sum},
          {"cover", c.cover},          {"max_unit_deviation", c.max_unit_deviation}};
}

bool ParamRun::meets_eps() const {
  return solve.status == SolveStatus::NotRun || solve.certificate.min_det >= 0.5 * eps;
}

bool ParamRun::succeeded() const {
  const SolveStatus s = solve.status;
  if (!meets_eps()) return false;
  // a converged solve whose own end point is not a valid map (the map is then an earlier iterate
  // or the start) did not deliver what was asked
  return valid && (s == SolveStatus::NotRun ||
                   ((s == SolveStatus::Converged || s == SolveStatus::Acceptable) && solve.end_state == EndState::FinalIterate));
}

std::string stuck_at_start(const SolverSummary& s) {
  if (s.status != SolveStatus::Failed && s.status != SolveStatus::Infeasible && s.status != SolveStatus::InvalidStart)
    return "";
  const std::string how = std::string(to_string(s.status)) + ", " + s.native_status;
  if (s.iterations == 0) return how + " after 0 steps";
  if (s.end_state == EndState::Start || s.end_state == EndState::Invalid) return how + ", no valid iterate left the start";
  if (!(s.final_objective < s.initial_objective))
    return how + " after " + std::to_string(s.iterations) + " steps, none below the start's objective";
  return "";
}

ParamRun run_param(const TriMesh& mesh, const ParamRequest& req) {
  auto backend = create_backend(req.solver);
  if (!backend) throw std::invalid_argument("unknown or not compiled-in solver '" + req.solver + "'");
  return run_param(mesh, req, *backend);
}

void check_param_request(Backend& backend, const ParamRequest& req) {
  if (const std::string why = backend.validate(req.solver_options); !why.empty()) throw std::invalid_argument(why);
  if (req.allow_invalid_start && !backend.info().accepts_invalid_start) {
    std::string can;
    for (const auto& b : available_backends())
      if (b.accepts_invalid_start) can += (can.empty() ? "" : ", ") + b.name;
    throw std::invalid_argument("--allow-invalid-start: the " + backend.info().name +
                                " back-end cannot start from a map that is not valid (it needs every det > 0 at its "
                                "start); back-ends that can: " + (can.empty() ? "none in this build" : can));
  }
  if (req.objective == ObjectiveKind::Distortion && !backend.info().distortion_objective) {
    std::string can;
    for (const auto& b : available_backends())
      if (b.distortion_objective && b.name != "none") can += (can.empty() ? "" : ", ") + b.name;
    throw std::invalid_argument("--objective distortion: the " + backend.info().name +
                                " back-end does not solve the distortion objective; back-ends that do: " +
                                (can.empty() ? "none in this build" : can));
  }
  if (!(req.objective_lambda >= 0) || !std::isfinite(req.objective_lambda))
    throw std::invalid_argument("--objective-lambda must be a finite number >= 0");
}

InitOptions start_options(const ParamRequest& req) {
  InitOptions o = req.init_options;
  o.laplace_min_det_fraction = req.eps_fraction;
  o.level_objective = req.objective;
  o.level_objective_lambda = req.objective_lambda;
  return o;
}

ParamRun run_param(const TriMesh& mesh, const ParamRequest& req, Backend& backend) {
  const auto t0 = Clock::now();
  check_param_request(backend, req);  // a bad option is a usage error, before any work
  ParamRun run;
  run.centre = surface_centroid(mesh);
  run.target = central_projection(mesh, run.centre);
  SphereProblem problem(mesh.F, run.target, req.eps_fraction, req.constraints);
  if (req.objective == ObjectiveKind::Distortion) {
    try {
      problem.set_distortion_objective(mesh.V, req.objective_lambda);
    } catch (const std::invalid_argument& e) {  // a zero-area input face: the mesh, not the request
      throw InputError(std::string("--objective distortion: ") + e.what());
    }
  }
  run.constraints = problem.num_constraints();
  run.eps = problem.eps();

  const InitOptions init_options = start_options(req);
  // --objective distortion, --init auto: from kDistortionMultilevelVertices vertices on the
  // multilevel start, whose levels solve the distortion objective too (coarse-to-fine).
  const bool computed = req.start.rows() == 0 && req.computed_start;
  const bool distortion_multilevel = req.objective == ObjectiveKind::Distortion && req.init == InitMethod::Auto &&
                                     req.start.rows() == 0 && !computed &&
                                     mesh.num_vertices() >= kDistortionMultilevelVertices;
  std::unique_ptr<AutoStarts> chain;
  if (req.start.rows() > 0) {
    if (req.start.rows() != mesh.num_vertices())
      throw std::invalid_argument("the given start has " + std::to_string(req.start.rows()) + " rows, the mesh " +
                                  std::to_string(mesh.num_vertices()) + " vertices");
    run.init.method = InitMethod::Given;
    run.init.X = req.start;
    run.init.certificate = certify_sphere_map(mesh.F, run.init.X);
    run.init.success = run.init.certificate.valid;
    run.init.message = "start read from " + req.start_source +
                       (run.init.success ? "" : ": not a certified-valid map (" + run.init.certificate.report() + ")");
  } else if (computed) {
    if (req.computed_start->X.rows() != mesh.num_vertices())
      throw std::invalid_argument("the computed start has " + std::to_string(req.computed_start->X.rows()) +
                                  " rows, the mesh " + std::to_string(mesh.num_vertices()) + " vertices");
    run.init = *req.computed_start;
  } else if (distortion_multilevel) {
    run.init = compute_start(mesh, run.target, InitMethod::Multilevel, init_options, req.eps_fraction);
    run.init.message = "auto (distortion objective, |V| >= " + std::to_string(kDistortionMultilevelVertices) +
                       "): multilevel start with distortion level solves; " + run.init.message;
  } else if (req.init == InitMethod::Auto) {
    chain = std::make_unique<AutoStarts>(mesh, run.target, init_options, req.eps_fraction);
    chain->next();
    run.init = chain->result();
  } else {
    run.init = compute_start(mesh, run.target, req.init, init_options, req.eps_fraction);
  }
  const double computed_time = computed ? req.computed_start->time_s : 0.0;  // made before t0, once
  run.time_init_s = seconds_since(t0) + computed_time;
  // --allow-invalid-start: a start that is not a valid map is solved from as it is (the back-end
  // can take it); its end is certified like any other.
  run.started_from_invalid = !run.init.success && req.allow_invalid_start && run.init.X.rows() == mesh.num_vertices() &&
                             run.init.X.allFinite();
  if (!run.init.success && !run.started_from_invalid) {
    run.solve.backend = req.solver;
    run.solve.status = SolveStatus::InvalidStart;
    run.solve.native_status = "not_started";
    run.solve.message = "the initial map (" + std::string(to_string(run.init.method)) +
                        ") is not a valid map: " + run.init.message;
    run.solve.X = run.init.X;
    run.solve.certificate = run.init.certificate;
    run.solve.end_state = EndState::Invalid;
    run.solve.initial_objective = run.solve.final_objective = problem.objective(run.init.X.data());
  } else {
    for (;;) {
      const auto t1 = Clock::now();
      run.solve = backend.solve(problem, run.init.X, req.solver_options);
      run.time_solve_s += seconds_since(t1);
      // --init auto: a start the back-end cannot leave is left for the next one in the auto order
      const std::string why = chain && chain->has_current() && !run.started_from_invalid ? stuck_at_start(run.solve) : "";
      if (why.empty()) break;
      chain->leave(req.solver + " could not leave the " + to_string(run.init.method) + " start (" + why + ")");
      const auto t2 = Clock::now();
      const bool more = chain->next();
      run.time_init_s += seconds_since(t2);
      if (!more) break;  // none left: the last solve is the result
      StartTry t;
      t.method = run.init.method;
      t.solve = std::move(run.solve);
      t.solve.X.resize(0, 3);
      t.why = why;
      run.left_starts.push_back(std::move(t));
      run.init = chain->result();
    }
    if (chain) {
      Points X = std::move(run.init.X);
      run.init = chain->result();  // the whole chain's message and attempts
      run.init.X = std::move(X);
    }
  }
  run.time_total_s = seconds_since(t0) + computed_time;
  run.valid = run.solve.end_state != EndState::Invalid && run.solve.certificate.valid;
  return run;
}

std::string below_eps_advice(const ParamRun& run, const TriMesh& mesh, double eps_fraction, InitMethod init_requested,
                             const std::string& solver) {
  const SolverSummary& s = run.solve;
  const double mean_det = run.eps / eps_fraction;  // 8 pi / |F|
  const double share = s.certificate.min_det / mean_det;  // the map's smallest det, as a fraction of the mean face's
  double total = 0, smallest = HUGE_VAL;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    const double area = 0.5 * (b - a).cross(c - a).norm();
    total += area;
    smallest = std::min(smallest, area);
  }
  const double face_share = total > 0 ? smallest * mesh.F.rows() / total : 0;  // smallest face / mean face
  std::ostringstream m;
  m.precision(3);
  m << "the map's smallest det is " << share << " of the mean face's det and the mesh's smallest face " << face_share
    << " of the mean face's area; ";
  const bool moved = s.iterations > 0 && s.end_state != EndState::Start;
  std::vector<std::string> tries;
  if (init_requested == InitMethod::Auto) {
    if (run.init.method != InitMethod::Multilevel && run.init.method != InitMethod::Given) tries.push_back("--init multilevel");
  } else if (init_requested != InitMethod::Multilevel) {
    tries.push_back("--init auto");
    tries.push_back("--init multilevel");
  }
  if (solver != "ipopt") tries.push_back("--solver ipopt");
  auto alternatives = [&](std::vector<std::string> t) {
    std::string out;
    for (size_t i = 0; i < t.size(); ++i) out += (i == 0 ? "" : i + 1 == t.size() ? " or " : ", ") + t[i];
    return out;
  };
  if (!moved) {
    m << solver << " could not move from the " << to_string(run.init.method) << " start";
    if (init_requested == InitMethod::Auto && !run.left_starts.empty()) {
      std::vector<std::string> left;
      for (const auto& t : run.left_starts) left.push_back(std::string("the ") + to_string(t.method) + " start");
      m << " (nor from " << alternatives(left) << ")";
    }
    m << ", so a smaller --eps is not the remedy";
    if (!tries.empty()) m << "; try " << alternatives(tries);
    return m.str();
  }
  if (face_share < eps_fraction && share >= 1e-3 * face_share && share >= 1e-12) {
    m << "a mesh whose faces differ in size by more than about 1/--eps needs a smaller --eps, e.g. --eps " << std::setprecision(2)
      << eps_fraction * s.certificate.min_det / run.eps;
    return m.str();
  }
  m << "the mesh's face sizes do not explain it, so a smaller --eps is not the remedy: the solve stopped before "
       "lifting the thin faces of its start";
  tries.insert(tries.begin(), "a larger --max-iter or --time-limit");
  m << "; try " << alternatives(tries);
  return m.str();
}

nlohmann::json run_identity() {
  char host[256] = {0};
  gethostname(host, sizeof(host) - 1);
  std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof(date), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return {{"revision", git_revision()},
          {"date", date},
          {"host", host},
          {"cpu", cpu_model()},
          {"hardware_threads", std::thread::hardware_concurrency()},
          {"compiler", std::string("g++ ") + __VERSION__},
#ifdef NDEBUG
          {"build", "release"},
#else
          {"build", "debug"},
#endif
          {"ipopt_version", SM_IPOPT_VERSION}};
}

nlohmann::json param_stats(const LoadedMesh& in, const std::string& input_path, const ParamRequest& req,
                           const ParamRun& run, double time_load_s) {
  const SolverSummary& s = run.solve;
  nlohmann::json j;
  j["input"] = input_path;
  j["vertices"] = in.mesh.num_vertices();
  j["faces"] = in.mesh.num_faces();
  j["edges"] = in.topology.edges;
  j["constraints"] = run.constraints;
  j["constraint_mode"] = to_string(req.constraints);
  j["objective_definition"] = {{"kind", to_string(req.objective)},
                               {"lambda", req.objective == ObjectiveKind::Distortion ? req.objective_lambda : 0.0}};
  j["eps_fraction"] = req.eps_fraction;
  j["eps"] = run.eps;
  j["reoriented_faces"] = in.reoriented_faces;
  j["polygons_triangulated"] = in.read.polygons_triangulated;
  j["centre"] = {run.centre.x(), run.centre.y(), run.centre.z()};
  j["init_requested"] = req.start.rows() > 0 ? "given" : to_string(req.init);
  if (req.start.rows() > 0) j["start_file"] = req.start_source;
  j["init"] = to_string(run.init.method);
  j["init_valid"] = run.init.success;
  j["allow_invalid_start"] = req.allow_invalid_start;
  j["started_from_invalid"] = run.started_from_invalid;
  j["init_iterations"] = run.init.iterations;
  j["init_message"] = run.init.message;
  // every start computed, why each one not used was left, and the solves from the left ones
  nlohmann::json attempts = nlohmann::json::array();
  for (const auto& a : run.init.attempts) {
    nlohmann::json aj = init_json(a);
    aj["used"] = a.method == run.init.method;
    for (const auto& t : run.left_starts)
      if (t.method == a.method) aj["solve"] = solve_json(t.solve);
    attempts.push_back(aj);
  }
  if (run.init.attempts.empty()) {
    attempts.push_back(init_json(run.init));
    attempts.back()["used"] = true;
  }
  j["init_attempts"] = attempts;
  nlohmann::json tried = nlohmann::json::array();  // the starts solved from, in order; the last one kept
  for (const auto& t : run.left_starts) tried.push_back(to_string(t.method));
  if (run.init.success || run.started_from_invalid) tried.push_back(to_string(run.init.method));
  j["starts_tried"] = tried;
  j["solver"] = req.solver;
  j["iterations"] = s.iterations;
  j["evaluations"] = {{"objective", s.objective_evaluations}, {"constraints", s.constraint_evaluations},
                      {"jacobian", s.jacobian_evaluations}, {"hessian", s.hessian_evaluations}};
  j["time_load_s"] = time_load_s;
  j["time_init_s"] = run.time_init_s;
  j["time_solve_s"] = run.time_solve_s;
  j["time_total_s"] = run.time_total_s;
  j["initial_objective"] = s.initial_objective;
  j["objective"] = s.final_objective;
  j["solver_objective"] = s.solver_objective;
  j["final_constraint_violation"] = s.final_constraint_violation;
  j["valid"] = run.valid;
  j["flipped_faces"] = s.certificate.flipped_faces;
  j["degenerate_faces"] = s.certificate.degenerate_faces;
  j["min_det"] = s.certificate.min_det;
  j["cover"] = s.certificate.cover;
  j["certificate"] = certificate_json(s.certificate);
  if (s.X.rows() == in.mesh.num_vertices() && run.valid) j["distortion"] = distortion_json(map_distortion(in.mesh, s.X));
  if (s.X.rows() == in.mesh.num_vertices() && run.target.rows() == s.X.rows()) {
    double f8 = 0;  // eq. 8 of the returned map, whatever the objective (comparable across objectives)
    for (Eigen::Index i = 0; i < s.X.rows(); ++i) f8 += 1 - run.target.row(i).dot(s.X.row(i));
    j["paper_objective"] = f8;
  }
  j["status"] = to_string(s.status);
  j["end_state"] = to_string(s.end_state);
  j["solver_status"] = s.native_status;
  j["solver_message"] = s.message;
  j["solver_version"] = s.backend_version;
  j["solver_brief"] = s.brief_report();
  j["limit"] = limit_json(s);
  j["phases"] = phases_json(s);
  j["succeeded"] = run.succeeded();
  j["meets_eps"] = run.meets_eps();
  nlohmann::json opts = nlohmann::json::object();
  for (const auto& kv : s.options_used) opts[kv.first] = kv.second;
  j["solver_options"] = opts;
  j["options"] = {{"max_iterations", req.solver_options.max_iterations},
                  {"tolerance", req.solver_options.tolerance},
                  {"time_limit_s", req.solver_options.time_limit_s},
                  {"laplace_max_iterations", req.init_options.laplace_max_iterations}};
  nlohmann::json trace = nlohmann::json::array();
  for (const auto& r : s.trace)
    trace.push_back({r.iteration, r.objective, r.constraint_violation, r.mu, r.time_s});
  j["trace_columns"] = {"iteration", "objective", "constraint_violation", "mu", "time_s"};
  j["trace"] = trace;
  j["identity"] = run_identity();
  return j;
}

void write_json_file(const std::string& path, const nlohmann::json& j) {
  // Invalid UTF-8 (e.g. in a file name) is replaced rather than failing after all the work.
  write_text_file(path, j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
}

void check_output_file(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) throw IOError("an output file name is empty");
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IOError(path + ": output directory " + dir.string() + " does not exist");
  if (access(dir.c_str(), W_OK) != 0) throw IOError(path + ": output directory " + dir.string() + " is not writable");
  if (fs::is_directory(path, ec)) throw IOError(path + ": is a directory, not an output file");
}

bool same_file(const std::string& a, const std::string& b) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec) && !ec) return true;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

}  // namespace sm
