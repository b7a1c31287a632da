// bench_newton: the native barrier-Newton back-end measured side by side with other back-ends
// (default: Ipopt) from the same start, in one process, on the same machine.
//
//   bench_newton [--solvers newton,ipopt] [--init auto|multilevel|...] [--local-unfold] [--time-limit S]
//                [--ipopt-time-limit S] [--opt KEY=VALUE]... [--ipopt-opt KEY=VALUE]... [--repeats N]
//                [--lod V] [--loop K] [--objective paper|distortion] [--out FILE.json] MESH...
//
// A front-end of the experiments runner (runner.hpp): the command line becomes a declaration with
// shared_start (MESH... x the solvers x the init x N repeats, every solver from the mesh's one
// start) run by sm::experiment::run_declaration, which loads, decimates and subdivides the meshes
// and makes the records; this program keeps them in one JSON array and prints its table.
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
// finished): the runner's record (sm::param_stats without the trace, peak_rss_mib, the load before
// and after, ...) with bench_newton's own names kept beside it: mesh (the name above), input (MESH
// as given), start_objective, objective_kind, load_before, load_after, message (the back-end's),
// revision, options (the back-end's options as used), local_unfold. A table is printed to
// stdout; for every mesh the relative objective gap and the speed-up of newton over each other
// back-end are printed.
//
// Exit codes: 0 every mesh was run (whatever the solvers' outcomes); 1 usage error (found before
// any work: bad numbers, unknown solver, init or back-end option, an objective a solver does not
// solve, an --out that is an input or cannot be written); 2 a mesh could not be read, was refused,
// or had no valid start (the others are still run); 4 --out cannot be written.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "program_args.hpp"
#include "runner.hpp"

namespace {

using namespace sm;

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
  double time_limit = 0, ipopt_time_limit = -1;  // < 0: ipopt's is --time-limit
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
  auto backend_options = [&](const std::string& solver) {  // --opt for newton, --ipopt-opt for ipopt
    return solver == "newton" ? nopt : solver == "ipopt" ? iopt : decltype(nopt){};
  };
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
    // every back-end, its options and the objective checked before any work (a bad option would
    // otherwise end the batch after the back-ends before it had run)
    for (const std::string& solver : solvers) {
      auto backend = create_backend(solver);
      if (!backend) throw std::invalid_argument("solver '" + solver + "' is not compiled in");
      ParamRequest req;
      req.solver = solver;
      req.objective = objective;
      req.solver_options.backend_options = backend_options(solver);
      check_param_request(*backend, req);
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
  // The command line as a declaration: MESH... x the solvers x the init x the repeats, every
  // solver from the mesh's one start.
  experiment::Declaration d;
  d.name = "bench_newton";
  d.inits = {parse_init_method(init)};
  d.constraints = {ConstraintMode::PerFace};
  d.repeats = repeats;
  d.time_limit_s = time_limit;
  d.objective = objective;
  d.shared_start = true;
  d.local_unfold = local_unfold;
  for (const std::string& solver : solvers)
    d.solvers.push_back({solver, solver, backend_options(solver), false, solver == "ipopt" ? ipopt_time_limit : -1});
  for (const std::string& spec : meshes) {
    experiment::MeshDecl md = experiment::make_mesh_decl(spec, lod, loop);  // data_dir empty: the path as given
    md.model = (is_generated_spec(spec) ? spec : std::filesystem::path(spec).stem().string()) +
               (lod > 0 ? "-lod" + std::to_string(lod) : "") + (loop > 0 ? "-loop" + std::to_string(loop) : "");
    d.meshes.push_back(md);
  }

  nlohmann::json records = nlohmann::json::array();
  struct Outcome {
    std::string solver;
    double objective, time_s;
  };
  std::vector<Outcome> outcomes;  // of the mesh being run, per solver: its last repeat
  std::printf("%-22s %7s %-8s %6s %9s %14s %-16s %-16s %6s %s\n", "mesh", "V", "solver", "iter", "solve_s",
              "objective", "status", "end_state", "MiB", "load");
  experiment::RunOptions o;
  o.program = "bench_newton";
  o.skip_bad_meshes = true;  // reported, the others run, exit 2
  o.on_no_start = [](const experiment::MeshDecl& md, const InitResult& start) {
    std::printf("%-22s init failed: %s\n", md.model.c_str(), start.message.c_str());
  };
  o.on_record = [&](const experiment::RunSpec& rs, const ParamRun& run, const nlohmann::json& runner_record) {
    const experiment::MeshDecl& md = d.meshes[rs.mesh];
    const SolverSummary& s = run.solve;
    nlohmann::json j = runner_record;  // bench_newton's own names beside the runner's
    j["mesh"] = md.model;
    j["input"] = md.file;
    j["start_objective"] = s.initial_objective;
    j["objective_kind"] = to_string(objective);
    j["load_before"] = runner_record.at("load_average_before");
    j["load_after"] = runner_record.at("load_average_after");
    j["message"] = s.message;
    j["revision"] = runner_record.at("identity").at("revision");
    j["options"] = runner_record.at("solver_options");
    records.push_back(j);
    if (!out.empty()) write_json_file(out, records);  // after every run; IOError: exit 4
    std::printf("%-22s %7d %-8s %6d %9.3f %14.9f %-16s %-16s %6.0f %s\n", md.model.c_str(), j.at("vertices").get<int>(),
                d.solvers[rs.solver].name.c_str(), s.iterations, run.time_solve_s, s.final_objective,
                to_string(s.status), to_string(s.end_state), j.at("peak_rss_mib").get<double>(),
                j.at("load_after").get<std::string>().c_str());
    std::fflush(stdout);
    if (rs.solver == 0 && rs.repeat == 0) outcomes.clear();
    if (rs.repeat == repeats - 1) outcomes.push_back({d.solvers[rs.solver].name, s.final_objective, run.time_solve_s});
    if (rs.solver + 1 == d.solvers.size() && rs.repeat == repeats - 1 && outcomes.size() >= 2 &&
        outcomes[0].solver == "newton") {
      for (size_t k = 1; k < outcomes.size(); ++k) {
        const Outcome &nw = outcomes[0], &other = outcomes[k];
        std::printf("  %s: newton vs %s: objective gap (newton - other) / other = %.3e, speed-up %.1fx\n",
                    md.model.c_str(), other.solver.c_str(),
                    (nw.objective - other.objective) / std::abs(other.objective), other.time_s / nw.time_s);
      }
    }
  };
  return experiment::run_declaration(d, o);
}
