// bench_newton: the native barrier-Newton back-end measured side by side with other back-ends
// (default: Ipopt) from the same start, in one process, on the same machine.
//
//   bench_newton [--solvers newton,ipopt] [--init auto|multilevel|...] [--local-unfold] [--time-limit S] [--ipopt-time-limit S]
//                [--opt KEY=VALUE]... [--ipopt-opt KEY=VALUE]... [--repeats N] [--lod V] [--loop K]
//                [--objective paper|distortion] [--out FILE.json] MESH...
//
// --lod V: every mesh decimated to V vertices first (sm::decimate_to_vertices, as Tables 1-2's LODs);
// --loop K: every mesh Loop-subdivided K times first (sm::loop_subdivide, about 4^K x the vertices,
// the same shape): with both, a scaling series of one shape below and above its own resolution.
// The mesh's name gets "-lodV" / "-loopK".
// --local-unfold: the start is unfold_locally(init's map) (starts/init_maps.hpp): v^0 kept wherever it
// is locally valid.
// MESH: a mesh file, or gen:icosphere:L / gen:bumpy:L (as sm_time_param), or gen:tube:S (a bent
// tube with S sides and 3 S rings, the same shape at every S: a scaling series whose v^0 folds). For every mesh the
// initial map is computed once and every back-end starts from it. One JSON record per (mesh,
// back-end, repeat) is written to --out (after every run, so a long batch keeps what it
// finished): iterations, solve time, objective, status, end state, certificate, the peak
// resident memory of the solve (VmHWM reset before it where the kernel allows), the load average
// before and after, and the newton back-end's message (its time split). A table is printed to
// stdout; for every mesh the relative objective gap and the speed-up of newton over each other
// back-end are printed.
//
// Exit codes: 0 every mesh was run (whatever the solvers' outcomes); 1 usage error (found before
// any work: bad numbers, unknown solver, init or back-end option, an --out that is an input or
// cannot be written); 2 a mesh could not be read, was refused, or had no valid start (the others
// are still run); 4 --out cannot be written.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "decimate.hpp"
#include "errors.hpp"
#include "experiment_common.hpp"
#include "program_args.hpp"
#include "init_maps.hpp"
#include "mesh.hpp"
#include "multilevel.hpp"
#include "pipeline.hpp"
#include "problem.hpp"
#include "revision.hpp"
#include "shapes.hpp"
#include "solver.hpp"
#include "timing.hpp"
#include "topology.hpp"

namespace {

using namespace sm;
using Clock = std::chrono::steady_clock;


std::vector<std::string> split(const std::string& s, char c) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, c))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::pair<std::string, std::string> key_value(const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos || eq == 0) throw std::invalid_argument("expected KEY=VALUE, got '" + kv + "'");
  return {kv.substr(0, eq), kv.substr(eq + 1)};
}

const char* kUsage =
    "usage: bench_newton [--solvers newton,ipopt] [--init auto|laplace|barycentric|tutte|multilevel] [--local-unfold]\n"
    "                    [--time-limit S] [--ipopt-time-limit S] [--opt KEY=VALUE]... [--ipopt-opt KEY=VALUE]...\n"
    "                    [--repeats N] [--lod V] [--loop K] [--objective paper|distortion] [--out FILE.json] MESH...\n"
    "  MESH: a mesh file, or gen:icosphere:L / gen:bumpy:L (L in 0..8) / gen:tube:S (S in 3..300)\n"
    "  --opt / --ipopt-opt: back-end options of newton / ipopt; --time-limit 0: none\n";

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> solvers = {"newton", "ipopt"}, meshes;
  std::string init = "auto", out;
  double time_limit = 0, ipopt_time_limit = -1;
  int repeats = 1, lod = 0, loop = 0;
  ObjectiveKind objective = ObjectiveKind::Paper;  // --objective: the problem's (and the multilevel levels') objective
  bool local_unfold = false;
  std::vector<std::pair<std::string, std::string>> nopt, iopt;
  const ProgramUsage program{"bench_newton", kUsage};
  CLI::App app{"bench_newton"};
  use_own_usage(app);
  std::string solvers_arg, time_limit_arg, ipopt_time_limit_arg, repeats_arg, lod_arg, loop_arg, objective_arg;
  std::vector<std::string> nopt_args, iopt_args;
  app.add_option("--solvers", solvers_arg);
  app.add_option("--init", init);
  app.add_flag("--local-unfold", local_unfold);
  app.add_option("--time-limit", time_limit_arg);
  app.add_option("--ipopt-time-limit", ipopt_time_limit_arg);
  app.add_option("--opt", nopt_args)->allow_extra_args(false);  // one KEY=VALUE per --opt
  app.add_option("--ipopt-opt", iopt_args)->allow_extra_args(false);
  app.add_option("--repeats", repeats_arg);
  app.add_option("--lod", lod_arg);
  app.add_option("--loop", loop_arg);
  app.add_option("--objective", objective_arg);
  app.add_option("--out", out);
  app.add_option("meshes", meshes);
  if (const int rc = parse_arguments(app, argc, argv, program); rc >= 0) return rc;
  try {
    // the numbers by experiment_common's strict parsers (plain decimals in range)
    if (!solvers_arg.empty()) solvers = split(solvers_arg, ',');
    if (!time_limit_arg.empty()) time_limit = parse_number_arg("--time-limit", time_limit_arg, 0, 1e9);
    if (!ipopt_time_limit_arg.empty())
      ipopt_time_limit = parse_number_arg("--ipopt-time-limit", ipopt_time_limit_arg, 0, 1e9);
    if (!repeats_arg.empty()) repeats = static_cast<int>(parse_integer_arg("--repeats", repeats_arg, 1, 1000000));
    if (!lod_arg.empty()) lod = static_cast<int>(parse_integer_arg("--lod", lod_arg, 4, 100000000));
    if (!loop_arg.empty()) loop = static_cast<int>(parse_integer_arg("--loop", loop_arg, 0, 4));
    if (!objective_arg.empty()) {
      if (objective_arg != "paper" && objective_arg != "distortion")
        throw std::invalid_argument("--objective must be paper or distortion");
      objective = objective_arg == "paper" ? ObjectiveKind::Paper : ObjectiveKind::Distortion;
    }
    for (const std::string& kv : nopt_args) nopt.push_back(key_value(kv));
    for (const std::string& kv : iopt_args) iopt.push_back(key_value(kv));
    if (meshes.empty()) throw std::invalid_argument("no mesh given");
    if (solvers.empty()) throw std::invalid_argument("--solvers names no back-end");
    parse_init_method(init);  // throws for an unknown one
    if (!nopt.empty() && std::find(solvers.begin(), solvers.end(), "newton") == solvers.end())
      throw std::invalid_argument("--opt given but newton is not among --solvers");
    if (!iopt.empty() && std::find(solvers.begin(), solvers.end(), "ipopt") == solvers.end())
      throw std::invalid_argument("--ipopt-opt given but ipopt is not among --solvers");
    // every back-end and its options checked before any work (a bad option would otherwise end
    // the batch after the back-ends before it had run)
    for (const std::string& solver : solvers) {
      auto backend = create_backend(solver);
      if (!backend) throw std::invalid_argument("solver '" + solver + "' is not compiled in");
      SolverOptions so;
      so.backend_options = solver == "newton" ? nopt : solver == "ipopt" ? iopt : decltype(nopt){};
      check_backend_options(*backend, so);
    }
    if (!out.empty())
      for (const std::string& m : meshes)
        if (!is_generated_spec(m) && same_file(m, out))
          throw std::invalid_argument("--out " + out + " is the input mesh " + m + "; refusing to overwrite it");
  } catch (const std::exception& e) {
    std::cerr << "bench_newton: " << e.what() << "\n" << kUsage;
    return 1;
  }
  if (!out.empty()) {
    try {
      check_output_file(out);
    } catch (const std::exception& e) {
      std::cerr << "bench_newton: " << e.what() << "\n";
      return 4;
    }
  }
  if (ipopt_time_limit < 0) ipopt_time_limit = time_limit;

  nlohmann::json records = nlohmann::json::array();
  bool bad_input = false;
  std::printf("%-22s %7s %-8s %6s %9s %14s %-16s %-16s %6s %s\n", "mesh", "V", "solver", "iter", "solve_s",
              "objective", "status", "end_state", "MiB", "load");
  for (const std::string& spec : meshes) {
    LoadedMesh lm;
    try {
      lm = load_mesh_spec(spec);
      if (lod > 0) {
        DecimateOptions dopt;
        dopt.target_vertices = lod;
        lm.mesh = decimate_to_vertices(lm.mesh, dopt).mesh;
      }
      if (loop > 0) lm.mesh = loop_subdivide(lm.mesh, loop);
      if (lod > 0 || loop > 0) check_mesh_or_throw(lm.mesh, spec, &lm.topology, &lm.reoriented_faces);
    } catch (const std::exception& e) {
      std::cerr << "bench_newton: " << e.what() << "\n";
      bad_input = true;
      continue;
    }
    const TriMesh& mesh = lm.mesh;
    const Points target = central_projection(mesh, surface_centroid(mesh));
    SphereProblem problem(mesh.F, target, kDefaultEpsFraction);
    if (objective == ObjectiveKind::Distortion) problem.set_distortion_objective(mesh.V, kDefaultDistortionLambda);
    InitOptions init_options;
    init_options.level_objective = objective;
    const auto ti = Clock::now();
    InitResult start = compute_start(mesh, target, parse_init_method(init), init_options, kDefaultEpsFraction);
    std::string unfold_message;
    if (local_unfold && start.success) {
      InitResult lu = unfold_locally(mesh, target, start.X);
      unfold_message = lu.message;
      if (lu.success) start.X = lu.X;
    }
    const double t_init = seconds_since(ti);
    const std::string name = (spec.rfind("gen:", 0) == 0 ? spec : std::filesystem::path(spec).stem().string()) +
                             (lod > 0 ? "-lod" + std::to_string(lod) : "") + (loop > 0 ? "-loop" + std::to_string(loop) : "");
    if (!start.success) {
      std::printf("%-22s init failed: %s\n", name.c_str(), start.message.c_str());
      std::cerr << "bench_newton: " << spec << ": no valid start (" << start.message << ")\n";
      bad_input = true;
      continue;
    }
    struct Outcome {
      std::string solver;
      double objective, time_s;
    };
    std::vector<Outcome> outcomes;  // per solver: its last repeat
    for (const std::string& solver : solvers) {
      for (int r = 0; r < repeats; ++r) {
        auto backend = create_backend(solver);  // checked before the loop
        SolverOptions so;
        so.keep_trace = false;
        so.time_limit_s = solver == "ipopt" ? ipopt_time_limit : time_limit;
        if (solver == "newton") so.backend_options = nopt;
        if (solver == "ipopt") so.backend_options = iopt;
        const std::string load_before = load_average();
        reset_peak_rss();
        const auto ts = Clock::now();
        SolverSummary s = backend->solve(problem, start.X, so);
        const double t = seconds_since(ts);
        const long rss = peak_rss_kib();
        const std::string load_after = load_average();
        nlohmann::json j;
        j["mesh"] = name;
        j["input"] = spec;
        j["vertices"] = mesh.num_vertices();
        j["faces"] = mesh.num_faces();
        j["init"] = to_string(start.method);
        j["init_message"] = start.message;
        j["time_init_s"] = t_init;
        j["local_unfold"] = local_unfold ? unfold_message : "off";
        j["start_objective"] = s.initial_objective;
        j["solver"] = solver;
        j["repeat"] = r;
        j["iterations"] = s.iterations;
        j["time_solve_s"] = t;
        j["objective"] = s.final_objective;
        j["objective_kind"] = to_string(problem.objective_kind());
        j["status"] = to_string(s.status);
        j["end_state"] = to_string(s.end_state);
        j["valid"] = s.certificate.valid;
        j["certificate"] = certificate_json(s.certificate);
        j["peak_rss_mib"] = rss > 0 ? rss / 1024.0 : -1.0;
        j["load_before"] = load_before;
        j["load_after"] = load_after;
        j["message"] = s.message;
        j["revision"] = git_revision();
        nlohmann::json o = nlohmann::json::object();
        for (const auto& [k, v] : s.options_used) o[k] = v;
        j["options"] = o;
        records.push_back(j);
        if (!out.empty()) {
          try {
            write_json_file(out, records);
          } catch (const std::exception& e) {
            std::cerr << "bench_newton: " << e.what() << "\n";
            return 4;
          }
        }
        std::printf("%-22s %7d %-8s %6d %9.3f %14.9f %-16s %-16s %6.0f %s\n", name.c_str(), mesh.num_vertices(),
                    solver.c_str(), s.iterations, t, s.final_objective, to_string(s.status), to_string(s.end_state),
                    rss / 1024.0, load_after.c_str());
        std::fflush(stdout);
        if (r == repeats - 1) outcomes.push_back({solver, s.final_objective, t});
      }
    }
    if (outcomes.size() >= 2 && outcomes[0].solver == "newton") {
      for (size_t k = 1; k < outcomes.size(); ++k) {
        const Outcome &nw = outcomes[0], &o = outcomes[k];
        std::printf("  %s: newton vs %s: objective gap (newton - other) / other = %.3e, speed-up %.1fx\n",
                    name.c_str(), o.solver.c_str(), (nw.objective - o.objective) / std::abs(o.objective),
                    o.time_s / nw.time_s);
      }
    }
  }
  return bad_input ? 2 : 0;
}
