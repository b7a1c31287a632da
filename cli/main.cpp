// spheremorph command line: a thin layer over the library. It parses options, prints, and maps
// outcomes to exit codes; all the work is in the library.
//
// Exit codes: 0 ok; 1 usage error; 2 bad input (file unreadable or mesh refused);
//             3 solver failed, did not converge, or the map is not valid; 4 output cannot be written;
//             5 internal error.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "errors.hpp"
#include "morph.hpp"
#include "pipeline.hpp"
#include "timing.hpp"
#include "viewer_page.hpp"

namespace {

using namespace sm;
namespace fs = std::filesystem;

enum Exit { kOk = 0, kUsage = 1, kBadInput = 2, kSolveFailed = 3, kOutputError = 4, kInternal = 5 };

const char* kExitCodes =
    "Exit codes: 0 ok, 1 usage error, 2 bad input (unreadable file or mesh refused), "
    "3 solver failed / did not converge / map not valid, 4 output cannot be written, 5 internal error.";

nlohmann::json attributes_json(const SurfaceAttributes& a, const ReadInfo& ri, const TriMesh& mesh) {
  long extra = 0;  // vertices on a texture seam count once per further coordinate they carry
  if (a.has_uv() && a.uv_faces.rows() == mesh.F.rows()) {
    Eigen::MatrixXd keys(3 * mesh.F.rows(), 2);
    for (Eigen::Index c = 0; c < keys.rows(); ++c) keys.row(c) = a.uv.row(a.uv_faces(c / 3, c % 3));
    extra = std::max(0L, static_cast<long>(split_vertices(mesh.F, mesh.num_vertices(), keys).source.size()) - mesh.num_vertices());
  }
  nlohmann::json j = {{"vertex_colours", a.has_colour()},
                      {"texture_coordinates", a.has_uv() ? a.uv.rows() : 0},
                      {"texture_seam_splits", extra},
                      {"material", a.material},
                      {"not_carried", ri.attribute_notes}};
  j["texture"] = a.has_texture() ? nlohmann::json({{"path", a.texture->path}, {"width", a.texture->width}, {"height", a.texture->height}})
                                 : nlohmann::json(nullptr);
  return j;
}

int cmd_info(const std::string& in, bool json) {
  ReadInfo ri;
  TriMesh mesh;
  SurfaceAttributes attributes;
  try {
    mesh = read_mesh(in, &ri, &attributes);
  } catch (const InputError& e) {
    // --json answers every input with a record: one the reader refused has only its reason
    if (json)
      std::cout << nlohmann::json({{"input", in}, {"readable", false}, {"accepted", false}, {"problems", {e.what()}}})
                       .dump(2, ' ', false, nlohmann::json::error_handler_t::replace)
                << "\n";
    throw;
  }
  TopologyReport r = analyse_topology(mesh);
  if (json) {
    nlohmann::json j = {{"input", in},
                        {"readable", true},
                        {"vertices", r.vertices},
                        {"edges", r.edges},
                        {"faces", r.faces},
                        {"components", r.components},
                        {"boundary_edges", r.boundary_edges},
                        {"nonmanifold_edges", r.nonmanifold_edges},
                        {"nonmanifold_vertices", r.nonmanifold_vertices},
                        {"unused_vertices", r.unused_vertices},
                        {"degenerate_faces", r.degenerate_faces},
                        {"duplicate_faces", r.duplicate_faces},
                        {"euler_characteristic", r.euler_characteristic},
                        {"genus", r.genus},
                        {"orientable", r.orientable},
                        {"consistently_outward", r.outward},
                        {"polygons_triangulated", ri.polygons_triangulated},
                        {"attributes", attributes_json(attributes, ri, mesh)},
                        {"accepted", r.accepted},
                        {"problems", r.problems}};
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << in << "\n"
              << "  vertices              " << r.vertices << "\n"
              << "  edges                 " << r.edges << "\n"
              << "  faces                 " << r.faces << "\n"
              << "  components            " << r.components << "\n"
              << "  boundary edges        " << r.boundary_edges << "\n"
              << "  non-manifold edges    " << r.nonmanifold_edges << "\n"
              << "  non-manifold vertices " << r.nonmanifold_vertices << "\n"
              << "  unused vertices       " << r.unused_vertices << "\n"
              << "  repeated-vertex faces " << r.degenerate_faces << "\n"
              << "  duplicate faces       " << r.duplicate_faces << "\n"
              << "  Euler characteristic  " << r.euler_characteristic << "\n"
              << "  genus                 " << (r.genus >= 0 ? std::to_string(r.genus) : std::string("n/a")) << "\n"
              << "  orientable            " << (r.orientable ? "yes" : "no") << "\n"
              << "  polygons triangulated " << ri.polygons_triangulated << "\n"
              << "  attributes            " << attributes.describe() << "\n";
    for (const auto& note : ri.attribute_notes) std::cout << "    - not carried: " << note << "\n";
    if (r.accepted)
      std::cout << "  orientation           "
                << (r.outward ? "consistent, outward" : "will be re-oriented (inconsistent or inward)") << "\n";
    std::cout << "  accepted              " << (r.accepted ? "yes" : "no") << "\n";
    for (const auto& p : r.problems) std::cout << "    - " << p << "\n";
  }
  return r.accepted ? kOk : kBadInput;
}

int cmd_check(const std::string& in, const std::string& sphere) {
  LoadedMesh lm = load_and_check_mesh(in);
  // SPHERE must have IN's vertex order and faces (as param -o writes it, and as morph --sphere-a
  // and param --start require); the certificate is of those faces with SPHERE's positions.
  const Points X = read_sphere_map(sphere, lm.mesh, in);
  const Certificate c = certify_sphere_map(lm.mesh.F, X);
  std::cout << "certificate of " << sphere << " as a spherical map of " << in << "\n" << c.report();
  return c.valid ? kOk : kSolveFailed;
}

class Progress {
 public:
  explicit Progress(bool on) : on_(on) {}
  void operator()(const IterationRecord& r) {
    if (!on_) return;
    const auto now = std::chrono::steady_clock::now();
    if (r.iteration > 0 && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    std::fprintf(stderr, "\r  iter %5d  objective %.6e  violation %.2e  mu %.1e  %.2fs   ", r.iteration,
                 r.objective, r.constraint_violation, r.mu, r.time_s);
    std::fflush(stderr);
    printed_ = true;
  }
  void done() {
    if (printed_) std::fprintf(stderr, "\n");
  }

 private:
  bool on_;
  bool printed_ = false;
  std::chrono::steady_clock::time_point last_{};
};

struct ParamArgs {
  std::string input, output, stats, init = "auto", solver = "newton", constraints = "per-face";
  double eps = kDefaultEpsFraction, time_limit = 0, tol = 1e-6;
  int max_iter = 3000;
  int laplace_max_iter = InitOptions{}.laplace_max_iterations;
  std::vector<std::string> ipopt_options, solver_options;
  std::string start;  // param --start FILE
  bool quiet = false;
  bool allow_invalid_start = false;
  std::string objective = "paper";
  double objective_lambda = kDefaultDistortionLambda;
};

// The parameterization request of the options shared by `param` and `morph`.
ParamRequest param_request(const ParamArgs& a) {
  ParamRequest req;
  req.init = parse_init_method(a.init);
  req.solver = a.solver;
  if (a.constraints == "per-face") req.constraints = ConstraintMode::PerFace;
  else if (a.constraints == "paper") req.constraints = ConstraintMode::Paper;
  else throw std::invalid_argument("--constraints must be per-face or paper");
  req.eps_fraction = a.eps;
  req.solver_options.max_iterations = a.max_iter;
  req.solver_options.tolerance = a.tol;
  req.solver_options.time_limit_s = a.time_limit;
  req.init_options.laplace_max_iterations = a.laplace_max_iter;
  req.allow_invalid_start = a.allow_invalid_start;
  if (a.objective == "paper") req.objective = ObjectiveKind::Paper;
  else if (a.objective == "distortion") req.objective = ObjectiveKind::Distortion;
  else throw std::invalid_argument("--objective must be paper or distortion");
  req.objective_lambda = a.objective_lambda;
  for (const auto& kv : a.ipopt_options) {
    auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw std::invalid_argument("--ipopt-option expects KEY=VALUE, got '" + kv + "'");
    if (a.solver != "ipopt") throw std::invalid_argument("--ipopt-option given but --solver is " + a.solver);
    req.solver_options.backend_options.push_back({kv.substr(0, eq), kv.substr(eq + 1)});
  }
  for (const auto& kv : a.solver_options) {
    auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw std::invalid_argument("--solver-option expects KEY=VALUE, got '" + kv + "'");
    req.solver_options.backend_options.push_back({kv.substr(0, eq), kv.substr(eq + 1)});
  }
  return req;
}

// Registers the parameterization options on a subcommand (param, morph).
void add_param_options(CLI::App* c, ParamArgs& pa) {
  c->add_option("--init", pa.init, "initial map")->check(CLI::IsMember({"auto", "laplace", "barycentric", "tutte", "multilevel"}))->capture_default_str();
  c->add_option("--solver", pa.solver, "optimization back-end (see `spheremorph solvers`)")->capture_default_str();
  c->add_option("--constraints", pa.constraints, "per-face: one det >= eps per face; paper: three (the paper's |C|)")
      ->check(CLI::IsMember({"per-face", "paper"}))->capture_default_str();
  c->add_option("--objective", pa.objective,
                "paper: eq. 8, the paper's (default); distortion: the symmetric Dirichlet energy of the map + "
                "lambda x eq. 8 (see docs/method.md)")
      ->check(CLI::IsMember({"paper", "distortion"}))->capture_default_str();
  c->add_option("--objective-lambda", pa.objective_lambda, "weight of eq. 8 in the distortion objective")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  c->add_option("--eps", pa.eps, "orientation bound det >= eps as a fraction of the mean face's det 8*pi/|F|")
      ->check(CLI::Range(0.0, 0.9))->capture_default_str();
  c->add_option("--max-iter", pa.max_iter, "solver iteration limit")->check(CLI::PositiveNumber)->capture_default_str();
  c->add_option("--tol", pa.tol, "solver convergence tolerance")->check(CLI::PositiveNumber)->capture_default_str();
  c->add_option("--time-limit", pa.time_limit, "solver wall-clock limit in seconds (0: none)")->check(CLI::NonNegativeNumber)->capture_default_str();
  c->add_option("--laplace-max-iter", pa.laplace_max_iter, "cap of the Laplacian smoothing init")->check(CLI::PositiveNumber)->capture_default_str();
  c->add_option("--solver-option", pa.solver_options, "back-end option KEY=VALUE (repeatable; see `spheremorph solvers`)");
  c->add_option("--ipopt-option", pa.ipopt_options, "Ipopt option KEY=VALUE (repeatable; --solver ipopt only)");
  c->add_flag("--allow-invalid-start", pa.allow_invalid_start,
              "solve from the start even when it is not a valid map (back-ends with accepts_invalid_start: ipopt); "
              "the end is still certified");
  c->add_flag("-q,--quiet", pa.quiet, "no progress or summary on stderr");
}

int cmd_param(const ParamArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!is_writable_mesh_extension(a.output)) {
    std::cerr << "spheremorph: " << a.output << ": output extension must be .obj, .off or .ply\n";
    return kUsage;
  }
  check_output_file(a.output);
  if (!a.stats.empty()) check_output_file(a.stats);
  if (!a.stats.empty() && same_file(a.stats, a.output)) {
    std::cerr << "spheremorph: " << a.stats << ": --stats and -o name the same file\n";
    return kUsage;
  }
  for (const std::string& in : {a.input, a.start})
    for (const std::string& out : {a.output, a.stats})
      if (!in.empty() && !out.empty() && same_file(in, out)) {
        std::cerr << "spheremorph: " << out << ": is the input file " << in << "; refusing to overwrite it\n";
        return kUsage;
      }

  ParamRequest req = param_request(a);
  Progress progress(!a.quiet && isatty(STDERR_FILENO));
  req.solver_options.progress = [&progress](const IterationRecord& r) { progress(r); };

  LoadedMesh lm = load_and_check_mesh(a.input);
  const double t_load = seconds_since(t0);
  if (lm.reoriented_faces > 0 && !a.quiet)
    std::cerr << "spheremorph: " << a.input << ": " << lm.reoriented_faces
              << " face(s) re-oriented for a consistent outward orientation\n";
  if (!a.start.empty()) {
    req.start = read_sphere_map(a.start, lm.mesh, a.input);
    req.start_source = a.start;
  }
  ParamRun run = run_param(lm.mesh, req);
  progress.done();

  if (!a.stats.empty()) write_json_file(a.stats, param_stats(lm, a.input, req, run, t_load));
  const SolverSummary& s = run.solve;
  if (!a.quiet)
    std::cerr << "spheremorph: " << a.input << ": |V|=" << lm.mesh.num_vertices() << " |F|=" << lm.mesh.num_faces()
              << " |C|=" << run.constraints << "  init " << to_string(run.init.method) << " ("
              << run.init.iterations << " it, " << run.init.time_s << " s"
              << (run.started_from_invalid ? "; not a valid map, solved from as it is: --allow-invalid-start" : "")
              << ")  solver " << s.brief_report() << "  valid " << (run.valid ? "yes" : "NO") << "  total "
              << run.time_total_s << " s\n";
  if (!run.valid) {
    std::cerr << "spheremorph: " << a.input << ": no valid map: " << s.message << "\n"
              << s.certificate.report() << "nothing written to " << a.output << "\n";
    return kSolveFailed;
  }
  TriMesh out;
  out.V = s.X;
  out.F = lm.mesh.F;
  write_mesh(a.output, out);
  if (!run.succeeded()) {
    std::cerr << "spheremorph: " << a.input << ": ";
    if (!run.meets_eps())
      std::cerr << "the map's smallest det " << s.certificate.min_det << " is below the requested eps " << run.eps << " ("
                << to_string(s.status) << ", " << s.native_status << "; "
                << below_eps_advice(run, lm.mesh, a.eps, req.start.rows() > 0 ? InitMethod::Given : req.init, a.solver)
                << ")";
    else if (s.end_state == EndState::FinalIterate) {
      std::cerr << "solver did not converge (" << to_string(s.status) << ", " << s.native_status << ")";
      if (s.limit != SolveLimit::None) {  // the limit in effect: a back-end option may replace --max-iter
        std::ostringstream value;
        value << s.limit_value;
        const char* own = s.limit == SolveLimit::Time ? "--time-limit " : "--max-iter ";
        std::cerr << " at " << (s.limit_option.empty() ? own + value.str() : s.limit_option + "=" + value.str())
                  << (s.limit == SolveLimit::Evaluations ? " (objective evaluations)" : "");
      }
    }
    else
      std::cerr << "solver ended (" << to_string(s.status) << ") at a point that is not a valid map";
    std::cerr << "; the certified-valid " << to_string(s.end_state) << " was written to " << a.output << "\n";
    return kSolveFailed;
  }
  return kOk;
}

struct MorphArgs {
  std::string a, b, dir, sphere_a, sphere_b, size = "512x512";
  int frames = RenderOptions{}.frames;
  bool no_render = false, no_gif = false, no_viewer = false;
  std::string features, landmarks, feature_mode = "elastic";
  double landmark_weight = features::GuidedOptions{}.landmark_weight;
};

// --features defaults to none, or to landmarks when --landmarks is given.
FeatureRequest feature_request(const MorphArgs& m, const ParamRequest& param) {
  FeatureRequest fr;
  fr.source = m.features.empty() ? (m.landmarks.empty() ? FeatureSource::None : FeatureSource::Landmarks)
                                 : parse_feature_source(m.features);
  if (!m.landmarks.empty() && (fr.source == FeatureSource::None || fr.source == FeatureSource::Auto))
    throw std::invalid_argument("--landmarks is used with --features landmarks or both, not " +
                                std::string(to_string(fr.source)));
  fr.landmarks_path = m.landmarks;
  fr.guided.mode = features::parse_guided_mode(m.feature_mode);
  fr.guided.landmark_weight = m.landmark_weight;
  fr.guided.eps_fraction = param.eps_fraction;
  fr.guided.solver.max_iterations = param.solver_options.max_iterations;
  fr.guided.solver.tolerance = param.solver_options.tolerance;
  fr.guided.solver.time_limit_s = param.solver_options.time_limit_s;
  return fr;
}

// `spheremorph features IN -o OUT.ply [--json FILE]`: the feature stage's view of one mesh.
int cmd_features(const std::string& in, const std::string& out, const std::string& json_path) {
  if (fs::path(out).extension() != ".ply") throw std::invalid_argument(out + ": output extension must be .ply");
  for (const std::string& o : {out, json_path})
    if (!o.empty() && same_file(o, in)) {
      std::cerr << "spheremorph: " << o << ": is the input file " << in << "; refusing to overwrite it\n";
      return kUsage;
    }
  if (!json_path.empty() && same_file(json_path, out)) throw std::invalid_argument("--json and -o name the same file");
  check_output_file(out);
  if (!json_path.empty()) check_output_file(json_path);
  const LoadedMesh lm = load_and_check_mesh(in);
  const features::ModelFeatures f = features::analyse_features(lm.mesh);
  write_features_ply(out, lm.mesh, f);
  if (!json_path.empty()) {
    nlohmann::json j = model_features_json(lm.mesh, f);
    j["input"] = in;
    j["identity"] = run_identity();
    write_json_file(json_path, j);
  }
  std::cerr << "spheremorph: " << in << ": " << f.regions.regions.size() << " feature regions, "
            << f.regions.feature_points.size() << " feature points (max concavity "
            << f.concavity.relative.maxCoeff() << " sqrt(area)) in " << f.time_s << " s; written to " << out << "\n";
  return kOk;
}

int cmd_morph(const MorphArgs& m, const ParamArgs& pa) {
  MorphRequest req;
  req.param = param_request(pa);
  req.sphere_a = m.sphere_a;
  req.sphere_b = m.sphere_b;
  int w = 0, h = 0;
  char rest = 0;
  if (std::sscanf(m.size.c_str(), "%dx%d%c", &w, &h, &rest) != 2 || w < 16 || h < 16 || w > 8192 || h > 8192)
    throw std::invalid_argument("--size expects WxH with 16 <= W, H <= 8192, got '" + m.size + "'");
  req.render.width = w;
  req.render.height = h;
  req.render.frames = m.frames;
  req.render_frames = !m.no_render;
  req.make_gif = !m.no_gif;
  req.write_viewer = !m.no_viewer;
  req.features = feature_request(m, req.param);
  Progress progress(!pa.quiet && isatty(STDERR_FILENO));
  req.param.solver_options.progress = [&progress](const IterationRecord& r) { progress(r); };

  const MorphRun run = run_morph(m.a, m.b, m.dir, req);
  progress.done();
  if (!pa.quiet) {
    for (const auto& w : run.warnings) std::cerr << "spheremorph: warning: " << w << "\n";
    if (!run.viewer_note.empty()) std::cerr << "spheremorph: note: " << run.viewer_note << "\n";
    const OverlayResult& o = run.overlay;
    std::cerr << "spheremorph: morph " << m.a << " (|V|=" << run.a.input.mesh.num_vertices() << ") -> " << m.b
              << " (|V|=" << run.b.input.mesh.num_vertices() << "): merged |V|=" << o.on_a.num_vertices()
              << " |F|=" << o.on_a.num_faces() << " K=" << o.num_intersections << "; maps "
              << run.a.time_map_s + run.b.time_map_s << " s, overlay " << run.time_overlay_s << " s, render "
              << run.time_render_s << " s; written to " << m.dir << "\n";
    const FeatureStageRun& fst = run.features;
    if (fst.enabled)
      std::cerr << "spheremorph: features (" << to_string(fst.source) << ", " << features::to_string(req.features.guided.mode)
                << "): " << fst.pairs.size() << " pairs, residual " << fst.guided.residual_before << " -> "
                << fst.guided.residual_rotated << " (rotation) -> " << fst.guided.residual_after << " rad; "
                << run.time_features_s << " s\n";
  }
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"spheremorph: certified-valid spherical parameterization of closed genus-0 meshes"};
  app.footer(kExitCodes);
  app.require_subcommand(1);

  ParamArgs pa;
  auto* param = app.add_subcommand("param", "map a mesh to the unit sphere (certified valid)");
  param->add_option("IN", pa.input, "input mesh (.obj .off .ply .stl)")->required();
  param->add_option("-o,--output", pa.output, "output sphere map (.obj .off .ply): IN's vertex order and faces")->required();
  add_param_options(param, pa);
  param->add_option("--stats", pa.stats, "write the run record (JSON)");
  param->add_option("--start", pa.start,
                    "start from this certified spherical map of IN (as `param -o` writes it) instead of an initial map")
      ->excludes(param->get_option("--init"));
  param->footer(kExitCodes);

  std::string check_in, check_sphere;
  auto* check = app.add_subcommand("check", "certificate of a spherical map: exit 0 only if valid");
  check->add_option("IN", check_in, "the mesh")->required();
  check->add_option("SPHERE", check_sphere, "its spherical map (same vertex order)")->required();
  check->footer(kExitCodes);

  std::string info_in;
  bool info_json = false;
  auto* info = app.add_subcommand("info", "counts and topology checks of a mesh, and whether it is accepted");
  info->add_option("IN", info_in, "the mesh")->required();
  info->add_flag("--json", info_json, "print JSON");
  info->footer(kExitCodes);

  MorphArgs ma;
  ParamArgs mpa;
  auto* morph = app.add_subcommand("morph", "morph between two meshes: merged meshes, glTF morph target, rendered frames");
  morph->add_option("A", ma.a, "source mesh (t = 0)")->required();
  morph->add_option("B", ma.b, "target mesh (t = 1)")->required();
  morph->add_option("-o,--output", ma.dir, "output directory (created if missing; its parent must exist)")->required();
  morph->add_option("--frames", ma.frames, "rendered frames from t = 0 to 1")->check(CLI::Range(2, 10000))->capture_default_str();
  morph->add_option("--size", ma.size, "frame size WxH in pixels")->capture_default_str();
  morph->add_option("--sphere-a", ma.sphere_a, "precomputed certified spherical map of A (as `param -o` writes it)");
  morph->add_option("--sphere-b", ma.sphere_b, "precomputed certified spherical map of B");
  morph->add_flag("--no-render", ma.no_render, "skip the frames and the GIF");
  morph->add_flag("--no-gif", ma.no_gif, "skip the GIF (frames are still rendered)");
  morph->add_flag("--no-viewer", ma.no_viewer,
                  std::string("skip viewer.html, the interactive viewer (three.js; opens offline from file://). ") +
                      (viewer_template().empty() ? "Not in this build, which has no viewer template: " + std::string(viewer_template_missing())
                                                 : "This build has its template (viewer/)."));
  morph->add_option("--features", ma.features,
                    "feature pairs guiding B's map: none, auto (detected and matched), landmarks (--landmarks), both "
                    "[default: none, or landmarks when --landmarks is given]")
      ->check(CLI::IsMember({"none", "auto", "landmarks", "both"}));
  morph->add_option("--landmarks", ma.landmarks, "pairs 'vertex_of_A vertex_of_B' (0-based), one a line, # comments");
  morph->add_option("--feature-mode", ma.feature_mode,
                    "elastic: non-rigid, pairs meet (newton); paper: eqs. 12+13 on Ipopt; rotation: the closed form")
      ->check(CLI::IsMember({"elastic", "paper", "rotation"}))->capture_default_str();
  morph->add_option("--landmark-weight", ma.landmark_weight, "elastic: pull of a pair relative to a vertex's target")
      ->check(CLI::PositiveNumber)->capture_default_str();
  add_param_options(morph, mpa);
  morph->footer(kExitCodes);

  std::string feat_in, feat_out, feat_json;
  auto* feat = app.add_subcommand("features", "feature regions and points of a mesh (paper Section 5) for inspection");
  feat->add_option("IN", feat_in, "the mesh")->required();
  feat->add_option("-o,--output", feat_out, "PLY: regions as face colours, feature points as red vertices")->required();
  feat->add_option("--json", feat_json, "write the record (regions, graph, points, times)");
  feat->footer(kExitCodes);

  auto* solvers = app.add_subcommand("solvers", "list the compiled-in back-ends and their capabilities");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kOk : kUsage;
  }

  try {
    if (*param) return cmd_param(pa);
    if (*morph) return cmd_morph(ma, mpa);
    if (*check) return cmd_check(check_in, check_sphere);
    if (*feat) return cmd_features(feat_in, feat_out, feat_json);
    if (*info) return cmd_info(info_in, info_json);
    if (*solvers) {
      for (const auto& b : available_backends()) {
        std::cout << b.name << " " << b.version << ": " << b.description << "\n    exact_hessian=" << b.exact_hessian
                  << " sparse=" << b.sparse << " sphere_as_constraints=" << b.handles_equalities
                  << " feasible_iterates=" << b.feasible_iterates << " edge_constraints=" << b.edge_constraints
                  << " accepts_invalid_start=" << b.accepts_invalid_start
                  << " distortion_objective=" << b.distortion_objective << "\n";
        if (!b.algorithms.empty()) {
          std::cout << "    algorithm=";
          for (size_t k = 0; k < b.algorithms.size(); ++k) std::cout << (k ? "|" : "") << b.algorithms[k];
          std::cout << " (default " << b.algorithms.front() << ")\n";
        }
      }
      return kOk;
    }
  } catch (const InputError& e) {
    std::cerr << "spheremorph: " << e.what() << "\n";
    return kBadInput;
  } catch (const SolveError& e) {
    std::cerr << "spheremorph: " << e.what() << "\n";
    return kSolveFailed;
  } catch (const IOError& e) {
    std::cerr << "spheremorph: " << e.what() << "\n";
    return kOutputError;
  } catch (const std::invalid_argument& e) {
    std::cerr << "spheremorph: " << e.what() << "\n";
    return kUsage;
  } catch (const std::exception& e) {
    std::cerr << "spheremorph: internal error: " << e.what() << "\n";
    return kInternal;
  }
  return kUsage;
}
