// sm_time_param: end-to-end timing of the parameterization pipeline (sm::run_param) over meshes.
//
//   sm_time_param [--solver ipopt] [--init auto] [--repeats N] [--time-limit S] [--max-iter N]
//                 [--out FILE.json [--append]] [--fit] MESH...
//   sm_time_param --report FILE.json [--fit]
//
// A front-end of the experiments runner (runner.hpp): the command line becomes a declaration
// (MESH... x the solver x the init x N repeats) run by sm::experiment::run_declaration, which
// loads the meshes and makes the records; this program keeps them in one JSON array and prints
// its table and fit.
//
// MESH is a mesh file (read and checked with sm::load_and_check_mesh) or a generated mesh:
// gen:icosphere:L (icosphere of subdivision level L), gen:bumpy:L (bumpy sphere of level L,
// amplitude 0.3, seed 7) or gen:tube:S (a bent tube with S sides), so the command runs without any
// downloaded data.
//
// Every mesh is run N times (--repeats, default 1). Every run's record (the runner's: sm::param_stats
// without the per-iteration trace, plus "repeat", "repeats", "env", "load_average_before" and the
// runner's other fields) is appended to a JSON array, written to --out after every run (so an
// interrupted batch keeps what it finished). A markdown table with
// one row per mesh (times: median over the repeats) is printed to stdout. With --append the records
// already in --out are kept and the new ones added (e.g. the large meshes with fewer repeats); the
// table and the fit then cover every record in the file. --report FILE prints the table (and --fit)
// of an existing records file without running anything.
//
// --fit: least-squares fit of log(time_total) and log(iterations) against log|V| over the meshes
// whose runs converged (median time; iterations of the median run), printed as exponents
// (time ~ c |V|^b). Meshes whose solve did not converge (time limit, failure) are listed and left
// out of the fit, since their times are censored.
//
// Exit codes: 0 every mesh was run (whatever the solver's outcome); 1 usage error (also an --out
// that is an input mesh); 2 a mesh could not be read or was refused (the others are still run), or
// the --append / --report file is not a file of run records; 4 the output cannot be written (its
// directory missing or unwritable, checked before any work).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "errors.hpp"
#include "program_args.hpp"
#include "runner.hpp"

namespace {

using namespace sm;
using sm::experiment::fmt;
namespace fs = std::filesystem;

const char* kUsage =
    "usage: sm_time_param [--solver NAME] [--init auto|laplace|barycentric|tutte] [--repeats N]\n"
    "                     [--time-limit S] [--max-iter N] [--out FILE.json [--append]] [--fit] MESH...\n"
    "       sm_time_param --report FILE.json [--fit]\n"
    "  MESH: a mesh file, or gen:icosphere:L / gen:bumpy:L (generated, level L in 0..8) / gen:tube:S (S in 3..300)\n"
    "  --solver      back-end (default ipopt)\n"
    "  --init        initial map (default auto)\n"
    "  --repeats     runs per mesh (default 1); table times are medians\n"
    "  --time-limit  solver wall-clock limit in seconds (default 0: none)\n"
    "  --max-iter    solver iteration limit (default: the library's)\n"
    "  --out         JSON array of run records (without trace)\n"
    "  --append      add to the records already in --out (table and fit cover them all)\n"
    "  --report      print the table (and --fit) of an existing records file; runs nothing\n"
    "  --fit         fit time and iterations against |V| (log-log least squares)\n";

struct Args {
  std::string solver = "ipopt", init = "auto", out;
  int repeats = 1;
  int max_iter = -1;
  double time_limit = 0;
  bool fit = false, append = false;
  std::string report;
  std::vector<std::string> meshes;
};

const ProgramUsage kProgram{"sm_time_param", kUsage};

[[noreturn]] void usage_error(const std::string& msg) { std::exit(kProgram.error(msg)); }

// A number or integer argument (experiment_common's strict parsers), or a usage error.
double number_arg(const std::string& opt, const std::string& s, double lo, double hi) {
  try {
    return parse_number_arg(opt, s, lo, hi);
  } catch (const std::invalid_argument& e) {
    usage_error(e.what());
  }
}
long integer_arg(const std::string& opt, const std::string& s, long lo, long hi) {
  try {
    return parse_integer_arg(opt, s, lo, hi);
  } catch (const std::invalid_argument& e) {
    usage_error(e.what());
  }
}

Args parse_args(int argc, char** argv) {
  Args a;
  std::string repeats, max_iter, time_limit;
  CLI::App app{"sm_time_param"};
  use_own_usage(app);
  app.add_option("--solver", a.solver);
  app.add_option("--init", a.init);
  app.add_option("--repeats", repeats);
  app.add_option("--max-iter", max_iter);
  app.add_option("--time-limit", time_limit);
  app.add_option("--out", a.out);
  app.add_option("--report", a.report);
  app.add_flag("--fit", a.fit);
  app.add_flag("--append", a.append);
  app.add_option("meshes", a.meshes);
  if (const int rc = parse_arguments(app, argc, argv, kProgram); rc >= 0) std::exit(rc);
  // the numbers by experiment_common's strict parsers (plain decimals in range, the same messages)
  if (!repeats.empty()) a.repeats = static_cast<int>(integer_arg("--repeats", repeats, 1, 1000000));
  if (!max_iter.empty())
    a.max_iter = static_cast<int>(integer_arg("--max-iter", max_iter, 1, std::numeric_limits<int>::max()));
  if (!time_limit.empty()) a.time_limit = number_arg("--time-limit", time_limit, 0, 1e9);
  return a;
}


std::string display_name(const std::string& spec) {
  if (spec.rfind("gen:", 0) == 0) return spec;
  return fs::path(spec).stem().string();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct MeshSummary {
  std::string name;
  int V = 0, F = 0;
  int runs = 0;
  std::string init;        // method used (for auto: what it fell to)
  int init_iterations = 0;
  std::string iterations;  // "44" or "44-46" when the repeats differ
  int median_iterations = 0;
  double t_init = 0, t_solve = 0, t_total = 0;  // medians
  double objective = 0;
  bool valid = false;
  bool converged = false;
  std::string status;
  std::string solver;
};

/// One row per input (in order of first appearance) from run records (param_stats objects).
std::vector<MeshSummary> summarise(const nlohmann::json& records) {
  std::vector<std::string> inputs;
  for (const auto& r : records) {
    const std::string in = r.at("input").get<std::string>();
    if (std::find(inputs.begin(), inputs.end(), in) == inputs.end()) inputs.push_back(in);
  }
  std::vector<MeshSummary> table;
  for (const std::string& in : inputs) {
    std::vector<const nlohmann::json*> g;
    for (const auto& r : records)
      if (r.at("input").get<std::string>() == in) g.push_back(&r);
    std::vector<double> t_init, t_solve, t_total;
    std::vector<int> iters;
    for (const auto* r : g) {
      t_init.push_back(r->at("time_init_s").get<double>());
      t_solve.push_back(r->at("time_solve_s").get<double>());
      t_total.push_back(r->at("time_total_s").get<double>());
      iters.push_back(r->at("iterations").get<int>());
    }
    MeshSummary ms;
    ms.name = display_name(in);
    ms.runs = static_cast<int>(g.size());
    ms.t_init = median(t_init);
    ms.t_solve = median(t_solve);
    ms.t_total = median(t_total);
    // The run whose total time is the (lower) median gives the other columns.
    std::vector<size_t> order(g.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t i, size_t j) { return t_total[i] < t_total[j]; });
    const nlohmann::json& mr = *g[order[(order.size() - 1) / 2]];
    ms.V = mr.at("vertices").get<int>();
    ms.F = mr.at("faces").get<int>();
    ms.init = mr.at("init").get<std::string>();
    ms.init_iterations = mr.at("init_iterations").get<int>();
    ms.median_iterations = mr.at("iterations").get<int>();
    const int imin = *std::min_element(iters.begin(), iters.end()), imax = *std::max_element(iters.begin(), iters.end());
    ms.iterations = imin == imax ? std::to_string(imin) : std::to_string(imin) + "-" + std::to_string(imax);
    ms.objective = mr.at("objective").get<double>();
    ms.valid = std::all_of(g.begin(), g.end(), [](const nlohmann::json* r) { return r->at("valid").get<bool>(); });
    ms.converged = std::all_of(g.begin(), g.end(), [](const nlohmann::json* r) { return r->at("succeeded").get<bool>(); });
    ms.status = mr.at("status").get<std::string>();
    ms.solver = mr.at("solver").get<std::string>();
    table.push_back(ms);
  }
  return table;
}

void print_table(const std::vector<MeshSummary>& table) {
  std::cout << "| mesh | V | F | init | init it | solver | iterations | time_init_s | time_solve_s | time_total_s | "
               "objective | valid | status | runs |\n"
            << "|---|---:|---:|---|---:|---|---:|---:|---:|---:|---:|---|---|---:|\n";
  for (const MeshSummary& m : table)
    std::cout << "| " << m.name << " | " << m.V << " | " << m.F << " | " << m.init << " | " << m.init_iterations
              << " | " << m.solver << " | " << m.iterations << " | " << fmt("%.3f", m.t_init) << " | "
              << fmt("%.3f", m.t_solve) << " | " << fmt("%.3f", m.t_total) << " | " << fmt("%.6g", m.objective)
              << " | " << (m.valid ? "yes" : "NO") << " | " << m.status << " | " << m.runs << " |\n";
  std::cout << "\nTimes are medians over the runs of each mesh; the other columns are those of the median run.\n";
}

void print_fit(const std::vector<MeshSummary>& table) {
  std::vector<double> lv, lt, li, ltpi;
  std::vector<std::string> left_out;
  for (const MeshSummary& m : table) {
    if (!m.converged || m.median_iterations < 1 || m.t_total <= 0) {
      left_out.push_back(m.name + " (" + m.status + ")");
      continue;
    }
    lv.push_back(std::log(static_cast<double>(m.V)));
    lt.push_back(std::log(m.t_total));
    li.push_back(std::log(static_cast<double>(m.median_iterations)));
    ltpi.push_back(std::log(m.t_solve / m.median_iterations));
  }
  const LineFit ft = fit_line(lv, lt), fi = fit_line(lv, li), fp = fit_line(lv, ltpi);
  std::cout << "\nLog-log least-squares fit against |V| over " << ft.n << " converged mesh(es)";
  if (!left_out.empty()) {
    std::cout << "; left out (not converged, times censored):";
    for (const auto& s : left_out) std::cout << " " << s;
  }
  std::cout << "\n";
  if (ft.n < 2) {
    std::cout << "  (need at least two converged meshes of different size)\n";
    return;
  }
  std::cout << "  time_total_s   ~ " << fmt("%.3g", std::exp(ft.intercept)) << " * |V|^" << fmt("%.3f", ft.slope)
            << "   (r^2 = " << fmt("%.3f", ft.r2) << ")\n"
            << "  iterations     ~ " << fmt("%.3g", std::exp(fi.intercept)) << " * |V|^" << fmt("%.3f", fi.slope)
            << "   (r^2 = " << fmt("%.3f", fi.r2) << ")\n"
            << "  solve s / iter ~ " << fmt("%.3g", std::exp(fp.intercept)) << " * |V|^" << fmt("%.3f", fp.slope)
            << "   (r^2 = " << fmt("%.3f", fp.r2) << ")\n"
            << "  (paper: time ~ O(|V|^2))\n";
}

nlohmann::json read_records(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot be read");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw InputError(path + ": not JSON: " + e.what());
  }
  if (!j.is_array()) throw InputError(path + ": not a JSON array of run records");
  try {
    summarise(j);  // every field the table reads, with its type
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": not a file of sm_time_param run records: " + e.what());
  }
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse_args(argc, argv);

  if (!a.report.empty()) {  // summarise existing records, run nothing
    try {
      const nlohmann::json records = read_records(a.report);
      const auto table = summarise(records);
      print_table(table);
      if (a.fit) print_fit(table);
    } catch (const std::exception& e) {
      std::cerr << "sm_time_param: " << e.what() << "\n";
      return 2;
    }
    return 0;
  }
  if (a.meshes.empty()) usage_error("no MESH given");

  // The command line as a declaration: MESH... x the solver x the init x the repeats.
  experiment::Declaration d;
  d.name = "sm_time_param";
  try {
    d.inits = {parse_init_method(a.init)};
  } catch (const std::invalid_argument& e) {
    usage_error(e.what());
  }
  if (!create_backend(a.solver)) usage_error("unknown or not compiled-in solver '" + a.solver + "'");
  d.solvers = {{a.solver, a.solver, {}, false, -1}};
  d.constraints = {ConstraintMode::PerFace};
  d.repeats = a.repeats;
  d.time_limit_s = a.time_limit;
  d.max_iterations = a.max_iter;
  for (const std::string& m : a.meshes) {
    experiment::MeshDecl md = experiment::make_mesh_decl(m);  // data_dir empty: the path as given
    md.model = display_name(m);
    d.meshes.push_back(md);
  }

  nlohmann::json records = nlohmann::json::array();
  if (!a.out.empty()) {
    for (const std::string& m : a.meshes)
      if (!is_generated_spec(m) && same_file(m, a.out))
        usage_error("--out " + a.out + " is the input mesh " + m + "; refusing to overwrite it");
    try {
      check_output_file(a.out);
    } catch (const std::exception& e) {
      std::cerr << "sm_time_param: " << e.what() << "\n";
      return 4;
    }
    if (a.append && fs::exists(a.out)) {
      try {
        records = read_records(a.out);
      } catch (const std::exception& e) {
        std::cerr << "sm_time_param: --append: " << e.what() << "\n";
        return 2;
      }
    }
  } else if (a.append) {
    usage_error("--append needs --out");
  }

  experiment::RunOptions o;
  o.program = "sm_time_param";
  o.skip_bad_meshes = true;  // reported, the others run, exit 2
  o.on_record = [&](const experiment::RunSpec& rs, const ParamRun& run, const nlohmann::json& rec) {
    records.push_back(rec);
    if (!a.out.empty()) write_json_file(a.out, records);  // after every run; IOError: exit 4
    std::cerr << "sm_time_param: " << d.meshes[rs.mesh].model << " run " << (rs.repeat + 1) << "/" << a.repeats
              << ": |V|=" << rec.at("vertices").get<int>() << " init " << to_string(run.init.method) << " ("
              << run.init.iterations << " it) solver " << run.solve.backend << " " << to_string(run.solve.status)
              << ", " << run.solve.iterations << " it, total " << fmt("%.3f", run.time_total_s) << " s, valid "
              << (run.valid ? "yes" : "NO") << "\n";
  };
  const int rc = experiment::run_declaration(d, o);
  if (rc == 4) return 4;

  const auto table = summarise(records);
  print_table(table);
  if (a.fit) print_fit(table);
  return rc;
}
