// The experiments runner (runner.hpp).
#include "runner.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>

#include "merge.hpp"
#include "multilevel.hpp"
#include "timing.hpp"

namespace sm::experiment {

namespace fs = std::filesystem;

namespace {

/// A start the runner makes itself (shared_start, local_unfold): the init's map as run_param's
/// first start (sm::compute_start), then unfold_locally where local_unfold asks for it.
struct Start {
  std::shared_ptr<const InitResult> init;
  std::string unfold = "off";  ///< the record's local_unfold: "off" or unfold_locally's message
};

Start make_start(const TriMesh& mesh, const ParamRequest& req, bool local_unfold) {
  const Points target = central_projection(mesh, surface_centroid(mesh));
  const auto t0 = std::chrono::steady_clock::now();
  auto r = std::make_shared<InitResult>(compute_start(mesh, target, req.init, start_options(req), req.eps_fraction));
  Start s;
  if (local_unfold && r->success) {
    InitResult lu = unfold_locally(mesh, target, r->X);
    s.unfold = lu.message;
    if (lu.success) r->X = std::move(lu.X), r->certificate = lu.certificate;
  }
  r->time_s = seconds_since(t0);
  s.init = std::move(r);
  return s;
}

}  // namespace

int run_matrix(const std::string& file, const RunOptions& options) {
  Declaration d;
  try {
    d = read_declaration(file);
  } catch (const std::exception& e) {
    std::cerr << options.program << ": " << e.what() << "\n";
    return 2;
  }
  return run_declaration(d, options);
}

int run_declaration(const Declaration& d, const RunOptions& options) {
  const std::string& program = options.program;
  std::vector<RunSpec> mine;
  std::map<size_t, PreparedMesh> meshes;
  try {
    const std::vector<RunSpec> all = build_matrix(d);
    for (const std::string& k : options.only)
      if (std::none_of(all.begin(), all.end(), [&](const RunSpec& r) { return r.key == k; }))
        throw DeclarationError(d.path + ": --only " + k + ": no run of the matrix has this key (see --list)");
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
    if (needs_files && !d.data_dir.empty() && !fs::is_directory(d.data_dir))
      throw MissingData(d.path + ": the data folder " + d.data_dir.string() +
                        " does not exist (set data_dir, or fetch the shared meshes)");
    probe_solver_options(d);
    // Every mesh is checked (and decimated) before anything runs or is written; with --only (a
    // workflow's job per run) only the meshes of the chosen runs (--check: all of them). With
    // skip_bad_meshes each is loaded before its runs instead.
    const bool check = options.mode == RunOptions::Mode::Check;
    for (size_t m = 0; m < d.meshes.size() && !options.skip_bad_meshes; ++m) {
      const bool used = std::any_of(mine.begin(), mine.end(), [&](const RunSpec& r) { return r.mesh == m; });
      if (!used && !options.only.empty() && !check) continue;
      PreparedMesh pm = prepare_mesh(d, d.meshes[m]);
      if (used) meshes.emplace(m, std::move(pm));
    }
  } catch (const MissingData& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return 2;
  }
  if (options.mode == RunOptions::Mode::Check) {
    std::cout << d.path << ": " << mine.size() << " run(s), every mesh loaded and checked\n";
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
                      {"repeat", rs.repeat},
                      {"time_limit_s", make_request(d, rs, options.time_limit_s).solver_options.time_limit_s}});
    }
    const json listing = {{"name", d.name}, {"declaration", d.path}, {"time_limit_s", d.time_limit_s}, {"runs", runs}};
    std::cout << listing.dump(1) << "\n";
    return 0;
  }
  const bool write_files = !options.on_record;
  const fs::path dir = fs::path(options.out) / d.name;
  if (write_files) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (!fs::is_directory(dir)) {
      std::cerr << program << ": cannot create " << dir.string() << "\n";
      return 4;
    }
  }
  const char* omp_wait = std::getenv("OMP_WAIT_POLICY");
  const char* omp_threads = std::getenv("OMP_NUM_THREADS");
  const json env = {{"OMP_WAIT_POLICY", omp_wait ? omp_wait : ""}, {"OMP_NUM_THREADS", omp_threads ? omp_threads : ""}};
  const int total = static_cast<int>(build_matrix(d).size());
  int done = 0;
  bool left_out = false;        // skip_bad_meshes: a mesh or a start was left out
  std::set<size_t> bad_meshes;  // ... these
  std::set<std::pair<size_t, InitMethod>> bad_starts;
  std::map<std::pair<size_t, InitMethod>, Start> starts;  // shared_start: one per mesh and init
  for (const RunSpec& rs : mine) {
    const fs::path rec_path = dir / (rs.key + ".json");
    if (write_files && options.skip_existing && fs::exists(rec_path)) {
      // Only a record of this run counts as done: a file cut short by a crash, or anything else
      // under the name, would otherwise leave the run missing from every merge.
      std::string why;
      if (usable_record(rec_path, rs.key, why)) {
        std::cerr << program << ": [" << rs.index << "] " << rs.key << ": record exists, skipped\n";
        continue;
      }
      std::cerr << program << ": [" << rs.index << "] " << rs.key << ": " << rec_path.string()
                << " is not a usable run record (" << why << "): run again\n";
    }
    const MeshDecl& md = d.meshes[rs.mesh];
    if (bad_meshes.count(rs.mesh) || bad_starts.count({rs.mesh, rs.init})) continue;
    if (!meshes.count(rs.mesh)) {  // skip_bad_meshes: loaded before its first run, the one before dropped
      meshes.clear();
      starts.clear();
      try {
        meshes.emplace(rs.mesh, load_mesh(d.data_dir, md));
      } catch (const std::exception& e) {
        std::cerr << program << ": " << e.what() << "\n";
        bad_meshes.insert(rs.mesh);
        left_out = true;
        continue;
      }
    }
    const PreparedMesh& pm = meshes.at(rs.mesh);
    ParamRequest req = make_request(d, rs, options.time_limit_s);
    std::string unfold = "off";
    if (d.shared_start || d.local_unfold) {
      const auto group = std::make_pair(rs.mesh, rs.init);
      const auto it = starts.find(group);
      const bool made = it == starts.end();
      const Start start = made ? make_start(pm.lm.mesh, req, d.local_unfold) : it->second;
      if (d.shared_start) starts.emplace(group, start);
      if (d.shared_start && options.skip_bad_meshes && !start.init->success) {
        std::cerr << program << ": " << md.file << ": no valid start (" << start.init->message << ")\n";
        if (options.on_no_start) options.on_no_start(md, *start.init);
        bad_starts.insert(group);
        left_out = true;
        continue;
      }
      req.computed_start = start.init;
      unfold = start.unfold;
    }
    const std::string load_before = load_average();
    ParamRun run;
    reset_peak_rss();
    try {
      run = run_param(pm.lm.mesh, req);
    } catch (const std::exception& e) {  // options were probed; anything here is unexpected
      std::cerr << program << ": [" << rs.index << "] " << rs.key << ": " << e.what() << "\n";
      return 2;
    }
    json rec = param_stats(pm.lm, md.spec(), req, run, pm.time_load_s);
    rec.erase("trace");
    rec.erase("trace_columns");
    rec["experiment"] = d.name;
    rec["declaration"] = d.path.empty() ? json(nullptr) : json(d.path);
    rec["run_key"] = rs.key;
    rec["run_index"] = rs.index;
    rec["matrix_size"] = total;
    rec["shard"] = std::to_string(options.shard_i) + "/" + std::to_string(options.shard_n);
    rec["model"] = md.model;
    rec["mesh"] = md.spec();
    rec["solver_label"] = d.solvers[rs.solver].label;
    rec["repeat"] = rs.repeat;
    rec["repeats"] = d.repeats;
    rec["time_limit_s"] = req.solver_options.time_limit_s;
    rec["shared_start"] = d.shared_start;
    rec["local_unfold"] = unfold;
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
      if (write_files) write_json_file(rec_path.string(), rec);
      else options.on_record(rs, run, rec);
    } catch (const std::exception& e) {
      std::cerr << program << ": " << e.what() << "\n";
      return 4;
    }
    ++done;
    if (write_files)
      std::cerr << program << ": [" << rs.index << "/" << total << "] " << rs.key
                << ": |V|=" << pm.lm.mesh.num_vertices() << " " << to_string(run.solve.status) << ", "
                << run.solve.iterations << " it, " << fmt("%.3f", run.time_total_s) << " s, valid "
                << (run.valid ? "yes" : "NO") << ", load " << load_before << "\n";
  }
  if (write_files)
    std::cerr << program << ": " << d.name << ": " << done << " run(s) written to " << dir.string() << "\n";
  return left_out ? 2 : 0;
}

}  // namespace sm::experiment
