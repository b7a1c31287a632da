// sm_experiment merge (merge.hpp).
#include "merge.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "atomic_file.hpp"
#include "declaration.hpp"
#include "errors.hpp"

namespace sm::experiment {

namespace fs = std::filesystem;

namespace {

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


}  // namespace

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

int merge_records(const MergeOptions& options) {
  const std::vector<std::string>& dirs = options.dirs;
  const std::string &csv = options.csv, &md = options.md, &plot = options.plot, &title = options.title,
                    &only_mode = options.constraints;
  const bool fit = options.fit;

  // Every output is checked before anything is read: two outputs naming one file, or an output
  // that is an input, would overwrite what the run reads or writes, and a missing folder would
  // only show after all the work. The plot's data and script go beside the PNG.
  std::vector<std::pair<std::string, std::string>> outputs;  // (what, path)
  if (!csv.empty()) outputs.emplace_back("--csv", csv);
  if (!md.empty()) outputs.emplace_back("--md", md);
  if (!plot.empty()) {
    if (plot.find_first_of("\r\n") != std::string::npos)
      throw UsageError("--plot: a path with a line break cannot be given to gnuplot");
    outputs.emplace_back("--plot", plot);
    outputs.emplace_back("--plot's data", plot + ".dat");
    outputs.emplace_back("--plot's script", plot + ".gp");
  }
  for (size_t a = 0; a < outputs.size(); ++a) {
    for (size_t b = a + 1; b < outputs.size(); ++b)
      if (same_file(outputs[a].second, outputs[b].second))
        throw UsageError(outputs[a].first + " " + outputs[a].second + " and " + outputs[b].first + " " +
                    outputs[b].second + " are the same file");
    for (const std::string& d : dirs)
      if (same_file(outputs[a].second, d))
        throw UsageError(outputs[a].first + " " + outputs[a].second + " is the input folder " + d);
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
          throw UsageError(o.first + " " + o.second + " is one of the records read (" + p.string() + ")");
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
         "maps are valid). nlopt's iterations are objective evaluations in records made before 1cdd916 (issue 15), "
         "its barrier rounds after.\n\n| model | V | init | constraints |";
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


}  // namespace sm::experiment
