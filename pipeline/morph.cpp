#include "morph.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include "atomic_file.hpp"
#include "errors.hpp"
#include "mesh_io.hpp"
#include "timing.hpp"
#include "viewer_page.hpp"

namespace sm {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The names run_morph writes (stats.json last: it marks a complete morph).
const char* const kOutputs[] = {"merged_a.obj",  "merged_b.obj", "merged_a.mtl", "merged_b.mtl", "texture_a.png",
                                "texture_b.png", "a_on_b.csv",   "b_on_a.csv",   "morph.glb",    "sphere_a.glb",
                                "sphere_b.glb",  "viewer.html",  "frames",       "morph.gif"};
const char* const kStats = "stats.json";
const char* const kStagingPrefix = ".morph-staging-";

nlohmann::json side_json(const MorphSide& s) {
  nlohmann::json j = {{"input", s.path},
                      {"vertices", s.input.mesh.num_vertices()},
                      {"faces", s.input.mesh.num_faces()},
                      {"reoriented_faces", s.input.reoriented_faces},
                      {"map_source", s.source},
                      {"time_load_s", s.time_load_s},
                      {"time_map_s", s.time_map_s},
                      {"certificate", certificate_json(s.certificate)},
                      {"attributes", s.input.attributes.describe()},
                      {"attribute_notes", s.input.read.attribute_notes},
                      {"distortion", distortion_json(map_distortion(s.input.mesh, s.sphere))}};
  if (s.has_run) {
    const SolverSummary& r = s.run.solve;
    j["param"] = {{"init", to_string(s.run.init.method)}, {"solver", r.backend},
                  {"status", to_string(r.status)},        {"end_state", to_string(r.end_state)},
                  {"iterations", r.iterations},           {"objective", r.final_objective},
                  {"time_init_s", s.run.time_init_s},     {"time_solve_s", s.run.time_solve_s}};
  }
  return j;
}

// Staging directory inside dir; removed on destruction unless committed.
class Staging {
 public:
  explicit Staging(const fs::path& dir) : dir_(dir), path_(dir / (kStagingPrefix + std::to_string(::getpid()))) {
    std::error_code ec;
    fs::remove_all(path_, ec);
    if (!fs::create_directory(path_, ec) || ec) throw IOError(dir.string() + ": cannot create a staging directory in it");
  }
  ~Staging() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  // Moves the staged outputs into dir: stale outputs of an earlier morph (stats.json first) are
  // removed, then the new ones renamed in, stats.json last.
  void commit() {
    remove_old(kStats);
    for (const char* name : kOutputs) remove_old(name);
    for (const char* name : kOutputs) move_in(name);
    move_in(kStats);
  }

 private:
  void remove_old(const char* name) {
    std::error_code ec;
    fs::remove_all(dir_ / name, ec);
    if (ec) throw IOError((dir_ / name).string() + ": an earlier output cannot be removed: " + ec.message());
  }
  void move_in(const char* name) {
    if (!fs::exists(path_ / name)) return;
    move_into_place((path_ / name).string(), (dir_ / name).string());
  }
  fs::path dir_, path_;
};

// Returns true when it created dir.
bool prepare_output_dir(fs::path dir) {
  dir = dir.lexically_normal();
  if (dir.filename().empty() && dir.has_parent_path()) dir = dir.parent_path();  // "out/" -> "out"
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) throw IOError(dir.string() + ": exists and is not a directory");
  if (!fs::exists(dir, ec)) {
    const fs::path parent = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
    if (!fs::is_directory(parent, ec)) throw IOError(dir.string() + ": parent directory " + parent.string() + " does not exist");
    if (!fs::create_directory(dir, ec) || ec) throw IOError(dir.string() + ": cannot be created: " + ec.message());
    return true;
  }
  if (::access(dir.c_str(), W_OK) != 0) throw IOError(dir.string() + ": is not writable");
  return false;
}

// Removes the staging directories in dir of morphs that no longer run: one killed (SIGKILL, a
// crash) could not remove its own, and nothing else ever would. A directory is removed only when
// its name is the prefix and a pid, and that pid is not ours and names no process (kill(pid, 0)
// fails with ESRCH; EPERM means another user's live process). Best effort: a failure is ignored.
void remove_abandoned_staging(const fs::path& dir) {
  std::error_code ec;
  const std::string prefix = kStagingPrefix;
  std::vector<fs::path> abandoned;  // removed after the listing, not while it is read
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::strtol(digits.c_str(), nullptr, 10);
    if (pid <= 0 || pid == static_cast<long>(::getpid())) continue;
    std::error_code ignored;
    if (::kill(static_cast<pid_t>(pid), 0) == -1 && errno == ESRCH && it->is_directory(ignored))
      abandoned.push_back(it->path());
  }
  for (const fs::path& p : abandoned) fs::remove_all(p, ec);
}

// Writes a vertex correspondence: per vertex of one mesh (in its order), the face of the other mesh
// containing its image and the barycentric coordinates for that face's corners F(face, 0..2),
// 17 significant digits (they read back bit-exact).
void write_correspondence(const std::string& path, const std::vector<int>& face, const Points& bary) {
  write_file_atomically(path, [&](std::FILE* f) {
    bool ok = std::fputs("vertex,face,u,v,w\n", f) >= 0;
    for (size_t i = 0; i < face.size() && ok; ++i) {
      const Eigen::Index r = static_cast<Eigen::Index>(i);
      ok = std::fprintf(f, "%zu,%d,%.17g,%.17g,%.17g\n", i, face[i], bary(r, 0), bary(r, 1), bary(r, 2)) > 0;
    }
    return ok;
  });
}

// The viewer page's data: the glTF files, the frames' camera, and what the morph was.
ViewerPage viewer_page(const MorphRun& run, const MorphRequest& req, std::string morph, std::string sphere_a,
                       std::string sphere_b) {
  ViewerPage page;
  page.title = fs::path(run.a.path).filename().string() + " \u2192 " + fs::path(run.b.path).filename().string();
  page.morph_glb = std::move(morph);
  page.sphere_a_glb = std::move(sphere_a);
  page.sphere_b_glb = std::move(sphere_b);
  page.camera = req.render;
  const OverlayResult& o = run.overlay;
  auto side = [](const MorphSide& s) {
    return s.path + " (|V|=" + std::to_string(s.input.mesh.num_vertices()) + ", |F|=" +
           std::to_string(s.input.mesh.num_faces()) + "; map: " + s.source + ")";
  };
  page.details = {{"A (t = 0)", side(run.a)},
                  {"B (t = 1)", side(run.b)},
                  {"merged", "|V|=" + std::to_string(o.on_a.num_vertices()) + ", |F|=" + std::to_string(o.on_a.num_faces()) +
                                 ", crossings K=" + std::to_string(o.num_intersections)},
                  {"revision", run_identity().value("revision", std::string("unknown"))}};
  return page;
}

// Removes a directory this run created if the run fails before putting anything in it.
struct RemoveIfLeftEmpty {
  fs::path dir;
  bool armed = false;
  ~RemoveIfLeftEmpty() {
    std::error_code ec;
    if (armed && fs::is_empty(dir, ec) && !ec) fs::remove(dir, ec);
  }
};
}  // namespace

Points read_sphere_map(const std::string& sphere_path, const TriMesh& mesh, const std::string& mesh_path) {
  const TriMesh s = read_mesh(sphere_path);
  if (s.num_vertices() != mesh.num_vertices())
    throw InputError(sphere_path + ": has " + std::to_string(s.num_vertices()) + " vertices, " + mesh_path + " has " +
                     std::to_string(mesh.num_vertices()));
  if (s.num_faces() != mesh.num_faces() || s.F != mesh.F)
    throw InputError(sphere_path + ": its faces are not those of " + mesh_path +
                     " (a spherical map must keep the mesh's vertex order and faces, as `spheremorph param -o` writes it)");
  return s.V;
}

MorphSide load_morph_side(const std::string& mesh_path) {
  MorphSide side;
  side.path = mesh_path;
  const auto t0 = Clock::now();
  side.input = load_and_check_mesh(mesh_path);
  side.time_load_s = seconds_since(t0);
  return side;
}

void map_morph_side(MorphSide& side, const std::string& sphere_path, const ParamRequest& param) {
  const std::string& mesh_path = side.path;
  const auto t1 = Clock::now();
  if (!sphere_path.empty()) {
    side.source = sphere_path;
    side.sphere = read_sphere_map(sphere_path, side.input.mesh, mesh_path);
    side.certificate = certify_sphere_map(side.input.mesh.F, side.sphere);
    if (!side.certificate.valid)
      throw InputError(sphere_path + ": is not a certified-valid spherical map of " + mesh_path + ":\n" +
                       side.certificate.report());
  } else {
    side.source = "param";
    side.run = run_param(side.input.mesh, param);
    side.has_run = true;
    if (!side.run.valid)
      throw SolveError(mesh_path + ": no valid spherical map: " + side.run.solve.message + "\n" +
                       side.run.solve.certificate.report());
    side.sphere = side.run.solve.X;
    side.certificate = side.run.solve.certificate;
  }
  side.time_map_s = seconds_since(t1);
}

MorphSide prepare_morph_side(const std::string& mesh_path, const std::string& sphere_path, const ParamRequest& param) {
  MorphSide side = load_morph_side(mesh_path);
  map_morph_side(side, sphere_path, param);
  return side;
}

MorphRun run_morph(const std::string& path_a, const std::string& path_b, const std::string& dir_path,
                   const MorphRequest& req) {
  const auto t0 = Clock::now();
  fs::path dir = fs::path(dir_path).lexically_normal();
  if (dir.filename().empty() && dir.has_parent_path()) dir = dir.parent_path();
  if (req.sphere_a.empty() || req.sphere_b.empty()) {  // a map will be computed: check the request first
    auto backend = create_backend(req.param.solver);
    if (!backend) throw std::invalid_argument("unknown or not compiled-in solver '" + req.param.solver + "'");
    check_param_request(*backend, req.param);
  }
  RemoveIfLeftEmpty guard{dir, prepare_output_dir(dir)};  // refuse an unusable DIR before any expensive work
  remove_abandoned_staging(dir);

  MorphRun run;
  run.a = load_morph_side(path_a);
  run.b = load_morph_side(path_b);
  std::vector<features::Landmark> landmarks;
  const FeatureRequest& fr = req.features;
  if (fr.source == FeatureSource::Landmarks || fr.source == FeatureSource::Both) {
    if (fr.landmarks_path.empty()) throw std::invalid_argument("--features " + std::string(to_string(fr.source)) + " needs --landmarks FILE");
    try {  // a bad landmark file is a usage error, found before any map is computed
      landmarks = features::read_landmarks(fr.landmarks_path, run.a.input.mesh.num_vertices(), run.b.input.mesh.num_vertices(),
                                           fr.source == FeatureSource::Landmarks ? min_pairs(fr.guided.mode) : 1);
    } catch (const InputError& e) {
      throw std::invalid_argument(e.what());
    }
  }
  map_morph_side(run.a, req.sphere_a, req.param);
  map_morph_side(run.b, req.sphere_b, req.param);
  for (const MorphSide* s : {&run.a, &run.b})
    if (s->has_run && !s->run.succeeded())
      run.warnings.push_back(s->path + ": the solver stopped before convergence (" + to_string(s->run.solve.status) +
                             "); its certified-valid " + to_string(s->run.solve.end_state) + " is used");

  if (fr.source != FeatureSource::None) {
    const auto tf = Clock::now();
    run.features = run_feature_stage(run.a.input.mesh, run.a.sphere, run.b.input.mesh, run.b.sphere, fr, landmarks);
    if (run.features.enabled) {
      run.b.sphere = run.features.guided.sphere;
      run.b.certificate = run.features.guided.certificate;
      const SolverSummary& gs = run.features.guided.solve;
      if (run.features.guided.solved && gs.status != SolveStatus::Converged && gs.status != SolveStatus::Acceptable)
        run.warnings.push_back("the feature-guided solve stopped before convergence (" + std::string(to_string(gs.status)) +
                               "); its certified-valid " + to_string(gs.end_state) + " is used");
    } else if (!run.features.note.empty()) {
      run.warnings.push_back(run.features.note);
    }
    run.time_features_s = seconds_since(tf);
  }

  const auto t1 = Clock::now();
  try {
    run.overlay = overlay_spherical_meshes(run.a.input.mesh, run.a.sphere, run.b.input.mesh, run.b.sphere, req.overlay);
  } catch (const InputError&) {
    throw;
  } catch (const std::runtime_error& e) {  // degeneracies not resolved within the retries
    throw SolveError(path_a + " and " + path_b + ": no overlay of the two maps: " + e.what());
  }
  run.time_overlay_s = seconds_since(t1);

  // Colours and textures of A and B onto the merged mesh, by the weights of its positions.
  const SurfaceAttributes &attr_a = run.a.input.attributes, &attr_b = run.b.input.attributes;
  if (!attr_a.empty() || !attr_b.empty())
    run.attributes = carry_attributes(run.overlay, run.a.input.mesh.F, attr_a, run.b.input.mesh.F, attr_b);
  for (const MorphSide* s : {&run.a, &run.b})
    for (const std::string& note : s->input.read.attribute_notes) run.warnings.push_back(s->path + ": " + note);

  Staging staging(dir);
  const auto t2 = Clock::now();
  const fs::path& st = staging.path();
  for (const auto& [side, name] : {std::pair{&run.attributes.a, "a"}, std::pair{&run.attributes.b, "b"}}) {
    const std::string texture = std::string("texture_") + name + ".png";
    if (side->has_texture()) write_png((st / texture).string(), *side->texture);
    const TriMesh& merged = side == &run.attributes.a ? run.overlay.on_a : run.overlay.on_b;
    write_mesh((st / (std::string("merged_") + name + ".obj")).string(), merged, side, side->has_texture() ? texture : "");
  }
  write_correspondence((st / "a_on_b.csv").string(), run.overlay.a_in_b_face, run.overlay.a_in_b_bary);
  write_correspondence((st / "b_on_a.csv").string(), run.overlay.b_in_a_face, run.overlay.b_in_a_bary);
  // Shaded by the inputs' own normals, carried like the attributes: t = 0 looks like A, t = 1 like B.
  auto carried_normals = [&](const TriMesh& m, bool side_b) {
    Points n = carry_vertex_values(run.overlay, side_b, vertex_normals(m.V, m.F));
    for (Eigen::Index i = 0; i < n.rows(); ++i) {
      const double len = n.row(i).norm();
      if (len > 0) n.row(i) /= len;
    }
    return n;
  };
  const MorphSurface surface =
      morph_surface(run.overlay.on_a.F, run.overlay.on_a.V, run.overlay.on_b.V, run.attributes.a, run.attributes.b,
                    carried_normals(run.a.input.mesh, false), carried_normals(run.b.input.mesh, true));
  std::string morph_bytes = morph_glb(surface);
  std::string sphere_a = morph_glb(run.a.input.mesh.F, run.a.sphere, run.a.input.mesh.V, "sphere_a", "A");
  std::string sphere_b = morph_glb(run.b.input.mesh.F, run.b.sphere, run.b.input.mesh.V, "sphere_b", "B");
  write_text_file((st / "morph.glb").string(), morph_bytes);
  write_text_file((st / "sphere_a.glb").string(), sphere_a);
  write_text_file((st / "sphere_b.glb").string(), sphere_b);
  run.time_export_s = seconds_since(t2);
  if (req.write_viewer) {
    const auto tv = Clock::now();
    const std::string_view tmpl = viewer_template();
    if (tmpl.empty()) {
      run.viewer_note = "no viewer.html written: this build has no viewer template: " + std::string(viewer_template_missing());
    } else {
      const std::string html = viewer_page_html(
          tmpl, viewer_page(run, req, std::move(morph_bytes), std::move(sphere_a), std::move(sphere_b)));
      write_text_file((st / "viewer.html").string(), html);
      run.viewer_written = true;
      run.viewer_bytes = html.size();
    }
    run.time_viewer_s = seconds_since(tv);
  }
  if (req.render_frames) {
    const auto t3 = Clock::now();
    std::error_code ec;
    fs::create_directory(st / "frames", ec);
    if (ec) throw IOError((st / "frames").string() + ": cannot be created");
    run.render = render_morph_frames(surface, (st / "frames").string(), req.render);
    if (req.make_gif) make_gif((st / "frames").string(), (st / "morph.gif").string());
    run.time_render_s = seconds_since(t3);
  }
  run.time_total_s = seconds_since(t0);
  write_json_file((st / kStats).string(), morph_stats(run, req));
  staging.commit();
  return run;
}

nlohmann::json morph_stats(const MorphRun& run, const MorphRequest& req) {
  const OverlayResult& o = run.overlay;
  nlohmann::json j;
  j["a"] = side_json(run.a);
  j["b"] = side_json(run.b);
  j["merged"] = {{"vertices", o.on_a.num_vertices()},
                 {"faces", o.on_a.num_faces()},
                 {"intersections", o.num_intersections},
                 {"vertices_from_a", o.num_a_vertices},
                 {"vertices_from_b", o.num_b_vertices},
                 {"degeneracy_retries", o.retries},
                 {"degeneracy_rotation_rad",
                  std::acos(std::clamp((o.rotation_b.trace() - 1) / 2, -1.0, 1.0))},
                 {"attributes_a", run.attributes.a.describe()},
                 {"attributes_b", run.attributes.b.describe()}};
  j["times_s"] = {{"load", run.a.time_load_s + run.b.time_load_s},
                  {"maps", run.a.time_map_s + run.b.time_map_s},
                  {"features", run.time_features_s},
                  {"overlay", run.time_overlay_s},
                  {"overlay_locate", o.time_locate_s},
                  {"overlay_trace", o.time_trace_s},
                  {"overlay_triangulate", o.time_triangulate_s},
                  {"projection", o.time_project_s},
                  {"attributes", run.attributes.time_s},
                  {"export", run.time_export_s},
                  {"viewer", run.time_viewer_s},
                  {"render", run.time_render_s},
                  {"total", run.time_total_s}};
  j["render"] = {{"enabled", req.render_frames},
                 {"frames", run.render.frames},
                 {"width", req.render.width},
                 {"height", req.render.height},
                 {"fps", run.render.fps},
                 {"samples", run.render.samples},
                 {"gl_renderer", run.render.gl_renderer},
                 {"gl_version", run.render.gl_version},
                 {"gif", req.render_frames && req.make_gif}};
  j["viewer"] = {{"requested", req.write_viewer},
                 {"written", run.viewer_written},
                 {"bytes", run.viewer_bytes},
                 {"note", run.viewer_note}};
  j["param"] = {{"init", to_string(req.param.init)},
                {"solver", req.param.solver},
                {"constraint_mode", to_string(req.param.constraints)},
                {"eps_fraction", req.param.eps_fraction}};
  j["features"] = feature_stage_json(run.features, req.features);
  j["warnings"] = run.warnings;
  j["identity"] = run_identity();
  return j;
}

}  // namespace sm
