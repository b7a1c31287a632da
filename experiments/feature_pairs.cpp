#include "feature_pairs.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "decimate.hpp"
#include "errors.hpp"
#include "experiment_common.hpp"
#include "feature_stage.hpp"
#include "pipeline.hpp"
#include "timing.hpp"

namespace sm {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

struct PairDecl {
  std::string a, b, name, key;
  int a_target = 0, b_target = 0;
  json paper = json::object();
};

struct PairsDeclaration {
  std::string path, name, description;
  fs::path data_dir;
  std::vector<PairDecl> pairs;
  std::vector<features::GuidedMode> modes;
  int repeats = 1, max_iterations = -1;
  double time_limit_s = 0, edge_band = features::GuidedOptions{}.edge_band;
};

[[noreturn]] void bad(const std::string& path, const std::string& what) { throw InputError(path + ": " + what); }

void check_keys(const json& j, const std::set<std::string>& allowed, const std::string& where, const std::string& path) {
  if (!j.is_object()) bad(path, where + " must be an object");
  for (const auto& kv : j.items())
    if (!allowed.count(kv.key())) bad(path, "unknown field '" + kv.key() + "' in " + where);
}

std::string safe_key(const std::string& s) {
  std::string k;
  for (char c : s) k += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '-';
  return k;
}

int int_field(const json& j, const char* key, int def, int lo, const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > 1000000000)
    bad(path, std::string("field '") + key + "' must be an integer >= " + std::to_string(lo));
  return v.get<int>();
}

double number_field(const json& j, const char* key, double def, double lo, double hi, const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  if (!v.is_number() || !(v.get<double>() >= lo && v.get<double>() <= hi))
    bad(path, std::string("field '") + key + "' must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v.get<double>();
}

std::string string_field(const json& j, const char* key, const std::string& def, const std::string& path) {
  if (!j.contains(key)) return def;
  if (!j.at(key).is_string()) bad(path, std::string("field '") + key + "' must be a string");
  return j.at(key).get<std::string>();
}

PairsDeclaration read_pairs_declaration(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot be read");
  json j;
  try {
    in >> j;
  } catch (const json::exception& e) {
    bad(path, std::string("not JSON: ") + e.what());
  }
  check_keys(j, {"name", "description", "data_dir", "pairs", "modes", "repeats", "time_limit_s", "max_iterations", "edge_band"},
             "the declaration", path);
  PairsDeclaration d;
  d.path = path;
  d.name = string_field(j, "name", "", path);
  if (d.name.empty() || safe_key(d.name) != d.name) bad(path, "field 'name' must be a non-empty file-name-safe string");
  d.description = string_field(j, "description", "", path);
  const std::string dd = string_field(j, "data_dir", "../shared/data/meshes", path);
  d.data_dir = fs::path(dd).is_absolute() ? fs::path(dd) : fs::path(SM_SOURCE_DIR) / dd;
  d.repeats = int_field(j, "repeats", 1, 1, path);
  d.max_iterations = int_field(j, "max_iterations", -1, 1, path);
  d.time_limit_s = number_field(j, "time_limit_s", 0, 0, 1e9, path);
  d.edge_band = number_field(j, "edge_band", d.edge_band, 1e-12, 1, path);
  if (!j.contains("pairs") || !j["pairs"].is_array() || j["pairs"].empty()) bad(path, "field 'pairs' must be a non-empty array");
  std::set<std::string> keys;
  for (const json& p : j["pairs"]) {
    check_keys(p, {"a", "b", "a_target_vertices", "b_target_vertices", "name", "paper"}, "a pair", path);
    PairDecl pd;
    pd.a = string_field(p, "a", "", path);
    pd.b = string_field(p, "b", "", path);
    if (pd.a.empty() || pd.b.empty()) bad(path, "every pair needs 'a' and 'b' mesh files");
    pd.a_target = int_field(p, "a_target_vertices", 0, 4, path);
    pd.b_target = int_field(p, "b_target_vertices", 0, 4, path);
    pd.name = string_field(p, "name", pd.a + "/" + pd.b, path);
    pd.key = safe_key(pd.name);
    if (!keys.insert(pd.key).second) bad(path, "pair '" + pd.name + "' is declared twice");
    if (p.contains("paper")) {
      check_keys(p["paper"], {"FP", "F", "C", "iterations", "time_s"}, "'paper' of " + pd.name, path);
      for (const auto& kv : p["paper"].items())
        if (!kv.value().is_number()) bad(path, "'paper." + kv.key() + "' of " + pd.name + " must be a number");
      pd.paper = p["paper"];
    }
    d.pairs.push_back(pd);
  }
  if (j.contains("modes")) {
    if (!j["modes"].is_array() || j["modes"].empty()) bad(path, "field 'modes' must be a non-empty array");
    for (const json& m : j["modes"]) {
      if (!m.is_string()) bad(path, "every mode must be a string");
      try {
        d.modes.push_back(features::parse_guided_mode(m.get<std::string>()));
      } catch (const std::invalid_argument& e) {
        bad(path, e.what());
      }
    }
  } else {
    d.modes = {features::GuidedMode::Rotation, features::GuidedMode::Paper, features::GuidedMode::Elastic};
  }
  return d;
}

LoadedMesh load_side(const PairsDeclaration& d, const std::string& file, int target, json& lod) {
  const fs::path p = d.data_dir / file;
  if (!fs::exists(p)) throw InputError(d.path + ": mesh " + file + " not found in " + d.data_dir.string());
  LoadedMesh lm = load_and_check_mesh(p.string());
  if (target > 0) {
    DecimateOptions o;
    o.target_vertices = target;
    const DecimateResult r = decimate_to_vertices(lm.mesh, o);
    lod = {{"source", file}, {"source_vertices", lm.mesh.num_vertices()}, {"vertices", r.mesh.num_vertices()},
           {"faces", r.mesh.num_faces()}};
    lm.mesh = r.mesh;
    lm.topology = r.topology;
  }
  return lm;
}

std::string fmt(double v, int prec) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(prec) << v;
  return s.str();
}
}  // namespace

int run_feature_pairs(int argc, char** argv) {
  CLI::App app{"sm_experiment pairs: feature-guided maps of declared mesh pairs (the paper's Table 3)"};
  std::string file, out = std::string(SM_SOURCE_DIR) + "/results/experiments";
  bool skip_existing = false, check = false;
  app.add_option("FILE", file, "pairs declaration (JSON)")->required();
  app.add_option("--out", out, "records go to OUT/<name>/")->capture_default_str();
  app.add_flag("--skip-existing", skip_existing, "leave runs whose record exists");
  app.add_flag("--check", check, "check the declaration and its meshes, run nothing");
  try {
    app.parse(argc - 1, argv + 1);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 1;
  }
  PairsDeclaration d;
  try {
    d = read_pairs_declaration(file);
    for (const PairDecl& p : d.pairs)
      for (const std::string& m : {p.a, p.b})
        if (!fs::exists(d.data_dir / m)) {
          std::cerr << "sm_experiment: " << file << ": mesh " << m << " not found in " << d.data_dir.string() << "\n";
          return 3;
        }
  } catch (const InputError& e) {
    std::cerr << "sm_experiment: " << e.what() << "\n";
    return 2;
  }
  if (check) return 0;
  const fs::path dir = fs::path(out) / d.name;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    std::cerr << "sm_experiment: " << dir.string() << ": cannot be created\n";
    return 4;
  }
  const int total = static_cast<int>(d.pairs.size() * d.modes.size()) * d.repeats;
  int done = 0;
  for (const PairDecl& p : d.pairs) {
    json lod_a, lod_b;
    LoadedMesh A, B;
    ParamRun ra, rb;
    bool mapped = false;
    for (features::GuidedMode mode : d.modes)
      for (int rep = 0; rep < d.repeats; ++rep) {
        ++done;
        const std::string key = p.key + "__" + features::to_string(mode) + "__r" + std::to_string(rep);
        const fs::path rec_path = dir / (key + ".json");
        if (skip_existing && fs::exists(rec_path)) {
          std::cerr << "[" << done << "/" << total << "] " << key << ": exists, skipped\n";
          continue;
        }
        try {
          if (!mapped) {  // the maps of a pair are shared by its modes and repeats
            A = load_side(d, p.a, p.a_target, lod_a);
            B = load_side(d, p.b, p.b_target, lod_b);
            ParamRequest pr;
            ra = run_param(A.mesh, pr);
            rb = run_param(B.mesh, pr);
            if (!ra.valid || !rb.valid) throw SolveError(p.name + ": no valid map of " + (ra.valid ? p.b : p.a));
            mapped = true;
          }
          FeatureRequest fr;
          fr.source = FeatureSource::Auto;
          fr.guided.mode = mode;
          fr.guided.edge_band = d.edge_band;
          fr.guided.solver.time_limit_s = d.time_limit_s;
          if (d.max_iterations > 0) fr.guided.solver.max_iterations = d.max_iterations;
          const std::string load_before = load_average();
          const auto t0 = std::chrono::steady_clock::now();
          const FeatureStageRun run = run_feature_stage(A.mesh, ra.solve.X, B.mesh, rb.solve.X, fr, {});
          const double wall = seconds_since(t0);
          json rec = feature_stage_json(run, fr);
          rec.erase("pairs");
          rec["kind"] = "feature_pair";
          rec["experiment"] = d.name;
          rec["run_key"] = key;
          rec["pair"] = p.name;
          rec["a"] = {{"file", p.a}, {"vertices", A.mesh.num_vertices()}, {"faces", A.mesh.num_faces()},
                      {"lod", lod_a}, {"map_time_s", ra.time_total_s}};
          rec["b"] = {{"file", p.b}, {"vertices", B.mesh.num_vertices()}, {"faces", B.mesh.num_faces()},
                      {"edges", 3 * B.mesh.num_faces() / 2}, {"lod", lod_b}, {"map_time_s", rb.time_total_s}};
          rec["guided_mode"] = features::to_string(mode);
          rec["valid"] = run.enabled && run.guided.valid;
          rec["time_stage_s"] = wall;
          rec["repeat"] = rep;
          rec["paper"] = p.paper;
          rec["load_average_before"] = load_before;
          rec["load_average_after"] = load_average();
          rec["identity"] = run_identity();
          write_json_file(rec_path.string(), rec);
          std::cerr << "[" << done << "/" << total << "] " << key << ": " << run.pairs.size() << " pairs, "
                    << (run.enabled ? "residual " + fmt(run.guided.residual_after, 4) + " rad" : run.note) << ", "
                    << fmt(wall, 3) << " s\n";
        } catch (const std::exception& e) {
          std::cerr << "sm_experiment: " << key << ": " << e.what() << "\n";
          return 3;
        }
      }
  }
  return 0;
}

int merge_feature_pairs(int argc, char** argv) {
  CLI::App app{"sm_experiment merge-pairs: the feature-pair records as a table (the paper's Table 3)"};
  std::vector<std::string> dirs;
  std::string csv, md;
  app.add_option("DIR", dirs, "record folders")->required();
  app.add_option("--csv", csv, "CSV output")->required();
  app.add_option("--md", md, "Markdown output");
  try {
    app.parse(argc - 1, argv + 1);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 1;
  }
  std::vector<json> recs;
  for (const std::string& d : dirs) {
    std::error_code ec;
    if (!fs::is_directory(d, ec)) {
      std::cerr << "sm_experiment: " << d << ": not a folder\n";
      return 2;
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(d))
      if (e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      std::ifstream in(f);
      json j;
      try {
        in >> j;
      } catch (const json::exception&) {
        continue;  // not a record (cut short): a rerun writes it again
      }
      if (j.value("kind", "") == "feature_pair") recs.push_back(j);
    }
  }
  if (recs.empty()) {
    std::cerr << "sm_experiment: no feature-pair records in the given folders\n";
    return 2;
  }
  std::ostringstream c, m;
  c << "pair,mode,repeat,FP,V_B,F_B,C,iterations,time_guided_s,time_detect_match_s,residual_before,residual_rotated,"
       "residual_after,rotation_disagreement,rigidity_error,valid,status,paper_FP,paper_F,paper_C,paper_iterations,"
       "paper_time_s,load\n";
  m << "| pair | mode | \\|FP\\| | F | \\|C\\| | iterations | time (s) | residual before -> rotated -> after (rad) | "
       "paper: \\|FP\\|, F, \\|C\\|, it., s | paper / ours time | load |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const json& r : recs) {
    const json solve = r.value("solve", json::object());
    const json res = r.value("residual_rad", json::object());
    const json pc = r.value("paper_check", json::object());
    const json paper = r.value("paper", json::object());
    const json times = r.value("times_s", json::object());
    const std::string mode = r.value("guided_mode", "");
    const int iters = solve.value("iterations", 0);
    const int C = solve.value("constraints", 0);
    const double t = times.value("guided", 0.0);
    const double tdm = times.value("detect", 0.0) + times.value("match", 0.0);
    const std::string load = r.value("load_average_before", "");
    c << '"' << r.value("pair", "") << "\"," << mode << ',' << r.value("repeat", 0) << ',' << r.value("num_pairs", 0) << ','
      << r["b"].value("vertices", 0) << ',' << r["b"].value("faces", 0) << ',' << C << ',' << iters << ',' << t << ','
      << tdm << ',' << res.value("before", 0.0) << ',' << res.value("rotated", 0.0) << ',' << res.value("after", 0.0) << ','
      << pc.value("rotation_disagreement_rad", 0.0) << ',' << pc.value("rigidity_error", 0.0) << ','
      << (r.value("valid", false) ? "yes" : "no") << ',' << solve.value("status", "closed_form") << ','
      << paper.value("FP", 0.0) << ',' << paper.value("F", 0.0) << ',' << paper.value("C", 0.0) << ','
      << paper.value("iterations", 0.0) << ',' << paper.value("time_s", 0.0) << ",\"" << load << "\"\n";
    const double pt = paper.value("time_s", 0.0);
    const std::string state = !r.value("enabled", false) ? " (skipped: too few pairs)" : r.value("valid", false) ? "" : " (not valid)";
    m << "| " << r.value("pair", "") << " | " << mode << state << " | "
      << r.value("num_pairs", 0) << " | " << r["b"].value("faces", 0) << " | " << (C ? std::to_string(C) : "-") << " | "
      << (solve.is_object() && solve.contains("iterations") ? std::to_string(iters) + (solve.value("status", "") == "converged" || solve.value("status", "") == "acceptable" ? "" : " (" + solve.value("status", "") + ")")
          : r.value("enabled", false) ? "closed form" : "-") << " | "
      << fmt(t, 4) << " | " << fmt(res.value("before", 0.0), 3) << " -> " << fmt(res.value("rotated", 0.0), 3)
      << " -> " << fmt(res.value("after", 0.0), 3) << " | ";
    if (!paper.empty())
      m << paper.value("FP", 0.0) << ", " << paper.value("F", 0.0) << ", " << paper.value("C", 0.0) << ", "
        << paper.value("iterations", 0.0) << ", " << paper.value("time_s", 0.0) << " | "
        << (t > 0 ? fmt(pt / t, 1) + "x" : "-");
    else
      m << "- | -";
    m << " | " << load << " |\n";
  }
  try {
    check_output_file(csv);
    if (!md.empty()) check_output_file(md);
    write_text_file(csv, c.str());
    if (!md.empty()) write_text_file(md, m.str());
  } catch (const IOError& e) {
    std::cerr << "sm_experiment: " << e.what() << "\n";
    return 4;
  }
  return 0;
}

}  // namespace sm
