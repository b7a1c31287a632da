// sm_experiment's declarations (declaration.hpp): reading and checking a declaration, its matrix
// of runs, the requests and the prepared meshes.
#include "declaration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include "decimate.hpp"
#include "errors.hpp"
#include "shapes.hpp"
#include "timing.hpp"

#ifndef SM_SOURCE_DIR
#define SM_SOURCE_DIR "."
#endif

namespace sm::experiment {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;


std::string safe_key(const std::string& s) {
  std::string k;
  for (char c : s) k += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '-';
  return k;
}

/// "a string", "an object", ... for messages (nlohmann's type_error names neither the field nor the file).
std::string got(const json& v) {
  if (v.is_string()) return "a string";
  if (v.is_number()) return "a number";
  if (v.is_boolean()) return "a boolean";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}

/// A number as JSON wrote it (for a range message), anything else by its type.
std::string got_value(const json& v) { return v.is_number() ? v.dump() : got(v); }

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  if (!in || !(s << in.rdbuf())) throw DeclarationError(path + ": cannot be read");
  return s.str();
}

/// The whole text as one JSON value. Content after the value is an error (a stream read stops
/// after the value and ignored the rest), and so is a key given twice in one object (nlohmann keeps
/// the last silently, so a declaration naming a field twice would run with one of the two).
/// Throws DeclarationError "PATH: not JSON: ..." or "PATH: key 'K' appears twice in one object".
json parse_json_text(const std::string& text, const std::string& path) {
  std::vector<std::set<std::string>> open;  // the keys seen so far of each object being parsed
  std::string twice;
  const json::parser_callback_t cb = [&](int, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::object_start) {
      open.emplace_back();
    } else if (event == json::parse_event_t::object_end) {
      if (!open.empty()) open.pop_back();
    } else if (event == json::parse_event_t::key && !open.empty()) {
      const std::string k = parsed.get<std::string>();
      if (!open.back().insert(k).second && twice.empty()) twice = k;
    }
    return true;
  };
  json j;
  try {
    j = json::parse(text, cb);
  } catch (const json::exception& e) {
    throw DeclarationError(path + ": not JSON: " + e.what());
  }
  if (!twice.empty()) throw DeclarationError(path + ": key '" + twice + "' appears twice in one object");
  return j;
}

// Typed fields of a declaration object: a wrong type or a value out of range is refused naming
// the field, where it is (`where`: empty at the top level, else e.g. " of mesh bunny.obj") and the file.
constexpr long long kIntMax = std::numeric_limits<int>::max();
constexpr double kMaxRuns = 1e6;     // a matrix beyond this is a typo (and would not fit in memory)

std::string fmt_count(double n) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(0) << n;
  return s.str();
}

DeclarationError field_error(const std::string& path, const std::string& key, const std::string& where,
                             const std::string& what) {
  return DeclarationError(path + ": field '" + key + "'" + where + " must be " + what);
}

std::string string_field(const json& j, const std::string& key, const std::string& def, const std::string& where,
                         const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  if (!v.is_string()) throw field_error(path, key, where, "a string, got " + got(v));
  return v.get<std::string>();
}

/// An int field in [lo, INT_MAX]. JSON's 5.0 or 1e3 is a float, not an integer: refused rather
/// than truncated, as is a number beyond int (which a conversion would wrap).
int integer_field(const json& j, const std::string& key, int def, int lo, const std::string& where,
                  const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  const std::string range = "an integer in [" + std::to_string(lo) + ", " + std::to_string(kIntMax) + "], got ";
  const bool in_range =
      v.is_number_unsigned()
          ? v.get<unsigned long long>() <= static_cast<unsigned long long>(kIntMax) && v.get<long long>() >= lo
          : v.is_number_integer() && v.get<long long>() >= lo && v.get<long long>() <= kIntMax;
  if (!in_range) throw field_error(path, key, where, range + got_value(v));
  return static_cast<int>(v.get<long long>());
}

double seconds_field(const json& j, const std::string& key, double def, const std::string& where,
                     const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  if (!v.is_number() || !(v.get<double>() >= 0 && v.get<double>() <= kMaxSeconds))
    throw field_error(path, key, where, "a number of seconds in [0, 1e9], got " + got_value(v));
  return v.get<double>();
}

bool bool_field(const json& j, const std::string& key, bool def, const std::string& where, const std::string& path) {
  if (!j.contains(key)) return def;
  const json& v = j.at(key);
  if (!v.is_boolean()) throw field_error(path, key, where, "true or false, got " + got(v));
  return v.get<bool>();
}

/// An entry of an array of names ("inits", "constraints").
std::string string_entry(const json& v, const std::string& array, const std::string& path) {
  if (!v.is_string()) throw DeclarationError(path + ": every entry of '" + array + "' must be a string, got " + got(v));
  return v.get<std::string>();
}

/// The paper's numbers of a mesh, {INIT: {"iterations": I, "time_s": T, "V": .., "F": .., "C": ..}},
/// checked as merge reads them later (numbers, under a known init), so that a typo is refused
/// before the runs rather than after them.
void check_paper(const json& paper, const std::string& mesh, const std::string& path) {
  const std::string where = path + ": mesh " + mesh + ": 'paper'";
  if (!paper.is_object())
    throw DeclarationError(where + " must be an object {INIT: {\"iterations\": I, \"time_s\": T, ...}}, got " +
                           got(paper));
  const std::set<std::string> fields = {"iterations", "time_s", "V", "F", "C"};
  for (const auto& kv : paper.items()) {
    try {
      parse_init_method(kv.key());
    } catch (const std::invalid_argument& e) {
      throw DeclarationError(where + ": " + e.what());
    }
    const json& nums = kv.value();
    if (!nums.is_object())
      throw DeclarationError(where + ": '" + kv.key() + "' must be an object of iterations, time_s, V, F, C, got " +
                             got(nums));
    for (const auto& f : nums.items()) {
      if (!fields.count(f.key()))
        throw DeclarationError(where + ": unknown field '" + f.key() + "' in '" + kv.key() +
                               "' (expected iterations, time_s, V, F, C)");
      if (!f.value().is_number() || !(f.value().get<double>() >= 0))
        throw DeclarationError(where + ": '" + kv.key() + "." + f.key() + "' must be a number >= 0, got " +
                               got_value(f.value()));
    }
  }
}

void check_fields(const json& j, const std::set<std::string>& allowed, const std::string& where,
                  const std::string& path) {
  for (const auto& kv : j.items())
    if (!allowed.count(kv.key()))
      throw DeclarationError(path + ": unknown field '" + kv.key() + "' in " + where);
}

std::string value_string(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) {
    std::ostringstream s;
    s.precision(17);
    s << v.get<double>();
    return s.str();
  }
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  throw std::invalid_argument("not a string or number");
}

MeshDecl make_mesh_decl(const std::string& file, int target_vertices, int loop) {
  MeshDecl md;
  md.file = file;
  md.target_vertices = target_vertices;
  md.loop = loop;
  const std::string stem = md.generated() ? file : fs::path(file).stem().string();
  const std::string loops = loop > 0 ? "-loop" + std::to_string(loop) : "";
  md.model = (target_vertices > 0 ? stem + "@" + std::to_string(target_vertices) : stem) + loops;
  md.key = safe_key((target_vertices > 0 ? stem + "-lod" + std::to_string(target_vertices) : stem) + loops);
  return md;
}

ObjectiveKind parse_objective(const std::string& s) {
  if (s == "paper") return ObjectiveKind::Paper;
  if (s == "distortion") return ObjectiveKind::Distortion;
  throw std::invalid_argument("objective must be paper or distortion, not '" + s + "'");
}

ConstraintMode parse_constraints(const std::string& s) {
  if (s == "per-face") return ConstraintMode::PerFace;
  if (s == "paper") return ConstraintMode::Paper;
  throw std::invalid_argument("constraints must be per-face or paper, not '" + s + "'");
}

Declaration read_declaration(const std::string& path) {
  const json j = parse_json_text(read_text(path), path);
  if (!j.is_object()) throw DeclarationError(path + ": expected a JSON object, got " + got(j));
  check_fields(j,
               {"name", "description", "data_dir", "meshes", "inits", "solvers", "constraints", "repeats",
                "time_limit_s", "max_iterations", "objective", "shared_start", "local_unfold"},
               "the declaration", path);
  Declaration d;
  d.path = path;
  auto need = [&](const char* k) -> const json& {
    if (!j.contains(k)) throw DeclarationError(path + ": missing field '" + std::string(k) + "'");
    return j.at(k);
  };
  auto fail = [&](const std::string& what) -> DeclarationError { return DeclarationError(path + ": " + what); };
  try {
    need("name");
    d.name = string_field(j, "name", "", "", path);
    if (d.name.empty() || safe_key(d.name) != d.name) throw fail("name must be non-empty and file-name safe");
    d.description = string_field(j, "description", "", "", path);
    const std::string dd = string_field(j, "data_dir", "../shared/data/meshes", "", path);
    d.data_dir = fs::path(dd).is_absolute() ? fs::path(dd) : fs::path(SM_SOURCE_DIR) / dd;
    try {
      d.objective = parse_objective(string_field(j, "objective", "paper", "", path));
    } catch (const std::invalid_argument& e) {
      throw fail(e.what());
    }
    d.shared_start = bool_field(j, "shared_start", false, "", path);
    d.local_unfold = bool_field(j, "local_unfold", false, "", path);

    const json& meshes = need("meshes");
    if (!meshes.is_array() || meshes.empty()) throw fail("'meshes' must be a non-empty array");
    std::set<std::string> keys;
    for (const json& m : meshes) {
      MeshDecl md;
      if (m.is_string()) {
        md.file = m.get<std::string>();
      } else if (m.is_object()) {
        check_fields(m, {"file", "target_vertices", "loop", "name", "paper"}, "a mesh", path);
        if (!m.contains("file")) throw fail("a mesh object needs 'file'");
        md.file = string_field(m, "file", "", " of a mesh", path);
        const std::string of = " of mesh " + md.file;
        md.target_vertices = integer_field(m, "target_vertices", 0, 4, of, path);
        md.loop = integer_field(m, "loop", 0, 0, of, path);
        if (md.loop > 4) throw field_error(path, "loop", of, "an integer in [0, 4], got " + std::to_string(md.loop));
        md.model = string_field(m, "name", "", of, path);
        if (m.contains("paper")) {
          md.paper = m.at("paper");
          check_paper(md.paper, md.file, path);
        }
      } else {
        throw fail("a mesh must be a string or an object, got " + got(m));
      }
      if (md.file.empty()) throw fail("empty mesh name");
      const MeshDecl named = make_mesh_decl(md.file, md.target_vertices, md.loop);
      if (md.model.empty()) md.model = named.model;
      md.key = named.key;
      if (!keys.insert(md.key).second) throw fail("mesh " + md.spec() + " is declared twice");
      d.meshes.push_back(md);
    }

    const json& inits = need("inits");
    if (!inits.is_array() || inits.empty()) throw fail("'inits' must be a non-empty array");
    for (const json& i : inits) {
      try {
        d.inits.push_back(parse_init_method(string_entry(i, "inits", path)));
      } catch (const std::invalid_argument& e) {
        throw fail(std::string("inits: ") + e.what());
      }
    }

    const json& solvers = need("solvers");
    if (!solvers.is_array() || solvers.empty()) throw fail("'solvers' must be a non-empty array");
    std::set<std::string> labels;
    for (const json& s : solvers) {
      SolverDecl sd;
      if (s.is_string()) {
        sd.name = s.get<std::string>();
      } else if (s.is_object()) {
        check_fields(s, {"name", "label", "options", "allow_invalid_start", "time_limit_s"}, "a solver", path);
        if (!s.contains("name")) throw fail("a solver object needs 'name'");
        sd.name = string_field(s, "name", "", " of a solver", path);
        sd.label = string_field(s, "label", "", " of solver " + sd.name, path);
        sd.allow_invalid_start = bool_field(s, "allow_invalid_start", false, " of solver " + sd.name, path);
        sd.time_limit_s = seconds_field(s, "time_limit_s", -1, " of solver " + sd.name, path);
        if (s.contains("options")) {
          if (!s.at("options").is_object()) throw fail("solver " + sd.name + ": 'options' must be an object");
          for (const auto& kv : s.at("options").items()) {
            try {
              sd.options.emplace_back(kv.key(), value_string(kv.value()));
            } catch (const std::exception&) {
              throw fail("solver " + sd.name + ": option " + kv.key() + " must be a string or number, got " +
                         got(kv.value()));
            }
          }
        }
      } else {
        throw fail("a solver must be a string or an object, got " + got(s));
      }
      if (sd.label.empty()) {
        sd.label = sd.name;
        for (const auto& [k, v] : sd.options) sd.label += "-" + v;
      }
      sd.label = safe_key(sd.label);
      const auto backend = create_backend(sd.name);
      if (!backend) throw fail("unknown or not compiled-in solver '" + sd.name + "'");
      if (sd.allow_invalid_start && !backend->info().accepts_invalid_start)
        throw fail("solver " + sd.name + ": allow_invalid_start, but the " + sd.name +
                   " back-end cannot start from a map that is not valid (see `spheremorph solvers`: accepts_invalid_start)");
      if (d.objective == ObjectiveKind::Distortion && !backend->info().distortion_objective)
        throw fail("solver " + sd.name + ": objective distortion, but the " + sd.name +
                   " back-end does not solve it (see `spheremorph solvers`: distortion_objective)");
      if (!labels.insert(sd.label).second) throw fail("solver label " + sd.label + " is declared twice");
      d.solvers.push_back(sd);
    }

    if (j.contains("constraints")) {
      const json& c = j.at("constraints");
      if (!c.is_array() || c.empty()) throw fail("'constraints' must be a non-empty array");
      for (const json& m : c) {
        try {
          d.constraints.push_back(parse_constraints(string_entry(m, "constraints", path)));
        } catch (const std::invalid_argument& e) {
          throw fail(e.what());
        }
      }
    } else {
      d.constraints.push_back(ConstraintMode::PerFace);
    }
    d.repeats = integer_field(j, "repeats", 1, 1, "", path);
    d.time_limit_s = seconds_field(j, "time_limit_s", 0.0, "", path);
    d.max_iterations = integer_field(j, "max_iterations", -1, 1, "", path);
    const double runs = static_cast<double>(d.meshes.size()) * d.constraints.size() * d.solvers.size() *
                        d.inits.size() * d.repeats;
    if (runs > kMaxRuns)
      throw fail("the matrix has " + fmt_count(runs) + " runs (meshes x constraints x solvers x inits x repeats), "
                 "more than " + fmt_count(kMaxRuns));
  } catch (const json::exception& e) {
    throw fail(std::string("a field has the wrong type: ") + e.what());
  }
  return d;
}

std::vector<RunSpec> build_matrix(const Declaration& d) {
  std::vector<RunSpec> runs;
  for (size_t m = 0; m < d.meshes.size(); ++m)
    for (ConstraintMode c : d.constraints)
      for (size_t s = 0; s < d.solvers.size(); ++s)
        for (InitMethod i : d.inits)
          for (int r = 0; r < d.repeats; ++r) {
            RunSpec rs;
            rs.index = static_cast<int>(runs.size());
            rs.mesh = m, rs.solver = s, rs.init = i, rs.constraints = c, rs.repeat = r;
            rs.key = d.meshes[m].key + "__" + to_string(i) + "__" + d.solvers[s].label + "__" + to_string(c) +
                     "__r" + std::to_string(r);
            runs.push_back(rs);
          }
  return runs;
}

ParamRequest make_request(const Declaration& d, const RunSpec& rs, double time_limit_s) {
  ParamRequest req;
  req.init = rs.init;
  req.solver = d.solvers[rs.solver].name;
  req.constraints = rs.constraints;
  const SolverDecl& s = d.solvers[rs.solver];
  req.solver_options.time_limit_s = time_limit_s >= 0     ? time_limit_s
                                    : s.time_limit_s >= 0 ? s.time_limit_s
                                                          : d.time_limit_s;
  req.objective = d.objective;
  if (d.max_iterations > 0) req.solver_options.max_iterations = d.max_iterations;
  req.solver_options.backend_options = d.solvers[rs.solver].options;
  req.solver_options.keep_trace = false;
  req.allow_invalid_start = d.solvers[rs.solver].allow_invalid_start;
  return req;
}

/// Back-end options are only checked by a solve: one on an octahedron, one iteration.
void probe_solver_options(const Declaration& d) {
  TriMesh oct = shapes::octahedron();
  for (const SolverDecl& s : d.solvers) {
    if (s.options.empty()) continue;
    ParamRequest req;
    req.init = InitMethod::Tutte;
    req.solver = s.name;
    req.solver_options.max_iterations = 1;
    req.solver_options.keep_trace = false;
    req.solver_options.backend_options = s.options;
    try {
      run_param(oct, req);
    } catch (const std::invalid_argument& e) {
      throw DeclarationError(d.path + ": solver " + s.label + ": " + e.what());
    }
  }
}

PreparedMesh load_mesh(const fs::path& data_dir, const MeshDecl& md) {
  PreparedMesh pm;
  const auto t0 = Clock::now();
  if (md.generated() || data_dir.empty()) {
    pm.lm = load_mesh_spec(md.file);  // gen:KIND:L, or a path as given; its InputError names it
  } else {
    const fs::path p = data_dir / md.file;
    if (!fs::exists(p)) throw InputError(md.file + " not found in " + data_dir.string());
    try {
      pm.lm = load_and_check_mesh(p.string());
    } catch (const InputError& e) {
      throw InputError(md.file + ": " + e.what());
    }
  }
  if (md.target_vertices > 0) {
    DecimateOptions o;
    o.target_vertices = md.target_vertices;
    const int from_v = pm.lm.mesh.num_vertices(), from_f = pm.lm.mesh.num_faces();
    DecimateResult r;
    try {
      r = decimate_to_vertices(pm.lm.mesh, o);
    } catch (const InputError& e) {
      throw InputError(md.spec() + ": " + e.what());
    }
    pm.lm.mesh = r.mesh;
    check_mesh_or_throw(pm.lm.mesh, md.spec(), &pm.lm.topology, &pm.lm.reoriented_faces);
    pm.lod = {{"source", md.file},           {"source_vertices", from_v},
              {"source_faces", from_f},      {"target_vertices", md.target_vertices},
              {"vertices", r.mesh.num_vertices()}, {"faces", r.mesh.num_faces()},
              {"genus", r.topology.genus},   {"collapses", r.collapses},
              {"guard_relaxations", r.guard_relaxations},
              {"method", "OpenMesh DecimaterT: ModQuadricT + ModNormalFlippingT + ModAspectRatioT"}};
  }
  if (md.loop > 0) {
    const int from_v = pm.lm.mesh.num_vertices();
    try {
      pm.lm.mesh = loop_subdivide(pm.lm.mesh, md.loop);
    } catch (const InputError& e) {
      throw InputError(md.spec() + ": " + e.what());
    }
    check_mesh_or_throw(pm.lm.mesh, md.spec(), &pm.lm.topology, &pm.lm.reoriented_faces);
    pm.loop = {{"levels", md.loop}, {"source_vertices", from_v}, {"vertices", pm.lm.mesh.num_vertices()},
               {"faces", pm.lm.mesh.num_faces()}, {"method", "Loop subdivision (sm::loop_subdivide)"}};
  }
  pm.time_load_s = seconds_since(t0);
  return pm;
}

PreparedMesh prepare_mesh(const Declaration& d, const MeshDecl& md) {
  try {
    return load_mesh(d.data_dir, md);
  } catch (const InputError& e) {
    throw DeclarationError(d.path + ": mesh " + e.what());
  }
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

}  // namespace sm::experiment
