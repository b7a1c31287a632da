// sm_experiment's runner (runner.hpp).
#include "runner.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>

#include "declaration.hpp"
#include "merge.hpp"

namespace sm::experiment {

namespace fs = std::filesystem;

int run_matrix(const std::string& file, const RunOptions& options) {
  Declaration d;
  std::vector<RunSpec> mine;
  std::map<size_t, PreparedMesh> meshes;
  try {
    d = read_declaration(file);
    const std::vector<RunSpec> all = build_matrix(d);
    for (const std::string& k : options.only)
      if (std::none_of(all.begin(), all.end(), [&](const RunSpec& r) { return r.key == k; }))
        throw DeclarationError(file + ": --only " + k + ": no run of the matrix has this key (see --list)");
    for (const RunSpec& r : all)
      if (r.index % options.shard_n == options.shard_i &&
          (options.only.empty() || std::find(options.only.begin(), options.only.end(), r.key) != options.only.end()))
        mine.push_back(r);
    if (options.mode == RunOptions::Mode::List) {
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
    const bool check = options.mode == RunOptions::Mode::Check;
    for (size_t m = 0; m < d.meshes.size(); ++m) {
      const bool used = std::any_of(mine.begin(), mine.end(), [&](const RunSpec& r) { return r.mesh == m; });
      if (!used && !options.only.empty() && !check) continue;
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
  if (options.mode == RunOptions::Mode::Check) {
    std::cout << file << ": " << mine.size() << " run(s), every mesh loaded and checked\n";
    return 0;
  }
  if (options.mode == RunOptions::Mode::ListJson) {  // what a workflow engine needs to schedule the runs
    json runs = json::array();
    for (const RunSpec& rs : mine) {
      const TriMesh& mesh = meshes.at(rs.mesh).lm.mesh;
      runs.push_back({{"index", rs.index},
                      {"key", rs.key},
                      {"mesh", d.meshes[rs.mesh].spec()},
                      {"vertices", mesh.num_vertices()},
                      {"faces", mesh.num_faces()},
                      {"solver", d.solvers[rs.solver].label},
                      {"init", to_string(rs.init)},
                      {"constraints", to_string(rs.constraints)},
                      {"repeat", rs.repeat}});
    }
    std::cout << json{{"name", d.name}, {"declaration", file}, {"time_limit_s", d.time_limit_s}, {"runs", runs}}.dump(1)
              << "\n";
    return 0;
  }
  const double limit = options.time_limit_s >= 0 ? options.time_limit_s : d.time_limit_s;
  const fs::path dir = fs::path(options.out) / d.name;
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
    if (options.skip_existing && fs::exists(rec_path)) {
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
    reset_peak_rss();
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
    rec["shard"] = std::to_string(options.shard_i) + "/" + std::to_string(options.shard_n);
    rec["model"] = md.model;
    rec["mesh"] = md.spec();
    rec["solver_label"] = d.solvers[rs.solver].label;
    rec["repeat"] = rs.repeat;
    rec["repeats"] = d.repeats;
    rec["time_limit_s"] = limit;
    rec["lod"] = pm.lod;
    rec["loop"] = pm.loop;
    const long rss = peak_rss_kib();  // of the start, the solve and the certificate (the mesh was loaded before)
    rec["peak_rss_mib"] = rss > 0 ? rss / 1024.0 : -1.0;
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

}  // namespace sm::experiment
