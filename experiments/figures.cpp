// sm_figures: the report's still pictures, rendered headless by the renderer's one GLSL program
// (render/: render_morph_frames with both shapes equal, so t does not matter; frame 0 is kept).
//
//   sm_figures distortion MESH -o PREFIX [--init I] [--solver S|none] [--lod N] [--size N]
//       the map of MESH (init I, back-end S; none: the start itself) with every face coloured by its
//       conformal distortion sigma1/sigma2 (paper Figure 1), on the sphere (PREFIX.sphere.png) and
//       on the mesh (PREFIX.mesh.png); a face the map folds is magenta. PREFIX.json: the record.
//   sm_figures features A [B] -o PREFIX [--lod N] [--size N]
//       the feature regions of A (paper Figure 4) as face colours, feature points dark; with B the
//       matched region pairs (paper Figure 7) in one colour on both (unmatched regions grey):
//       PREFIX.a.png, PREFIX.b.png, PREFIX.json.
//
// A mesh is a file or a gen: spec (experiment_common.hpp); --lod N decimates it to N vertices
// first (as the declarations' levels of detail). Every output is written atomically; nothing is
// written when the input is refused. Exit codes: 0 done, 1 usage, 2 bad input, 3 no map, 4 output
// not writable, 5 rendering failed.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "decimate.hpp"
#include "errors.hpp"
#include "experiment_common.hpp"
#include "matching.hpp"
#include "pipeline.hpp"
#include "render.hpp"

namespace {

using namespace sm;
namespace fs = std::filesystem;
using nlohmann::json;
using Rgb = std::array<float, 3>;

/// A ramp through dark blue, teal, yellow and red for x in [0, 1] (clamped).
Rgb ramp(double x) {
  static const Rgb stops[] = {
      {0.17f, 0.11f, 0.47f}, {0.13f, 0.57f, 0.55f}, {0.99f, 0.91f, 0.14f}, {0.84f, 0.15f, 0.16f}};
  x = std::clamp(x, 0.0, 1.0) * 3;
  const int k = std::min(2, static_cast<int>(x));
  const double f = x - k;
  Rgb c;
  for (int j = 0; j < 3; ++j) c[j] = static_cast<float>((1 - f) * stops[k][j] + f * stops[k + 1][j]);
  return c;
}

/// One still of (V, F) with a colour per face: every face gets its own three vertices (so colours
/// do not blend across edges) with the unsplit mesh's vertex normals (smooth shading).
void render_faces(const Points& V, const Faces& F, const std::vector<Rgb>& face_colour, const std::string& png,
                  int size, const std::array<double, 3>& view) {
  const Points N = vertex_normals(V, F);
  MorphSurface s;
  s.F.resize(F.rows(), 3);
  s.pos_a.resize(3 * F.rows(), 3);
  s.nrm_a.resize(3 * F.rows(), 3);
  s.colour_a.resize(3 * F.rows(), 4);
  for (Eigen::Index k = 0; k < F.rows(); ++k)
    for (int j = 0; j < 3; ++j) {
      const Eigen::Index r = 3 * k + j;
      s.F(k, j) = static_cast<int>(r);
      s.pos_a.row(r) = V.row(F(k, j));
      s.nrm_a.row(r) = N.row(F(k, j));
      s.colour_a.row(r) << face_colour[k][0], face_colour[k][1], face_colour[k][2], 1.0;
    }
  s.pos_b = s.pos_a, s.nrm_b = s.nrm_a, s.colour_b = s.colour_a;
  RenderOptions o;
  o.width = o.height = size;
  o.frames = 2;
  o.view_direction = view;
  // Frames go to a private folder beside the output; frame 0 is moved into place.
  const fs::path out(png);
  const fs::path dir = fs::path(temporary_path_beside(png, ".frames"));
  struct Cleanup {
    fs::path d;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(d, ec);
    }
  } cleanup{dir};
  render_morph_frames(s, dir.string(), o);
  move_into_place((dir / "frame_0000.png").string(), png);
}

TriMesh prepared_mesh(const std::string& spec, int lod, json& lod_record) {
  LoadedMesh lm = load_mesh_spec(spec);
  if (lod > 0) {
    DecimateOptions o;
    o.target_vertices = lod;
    const DecimateResult r = decimate_to_vertices(lm.mesh, o);
    lm.mesh = r.mesh;
    check_mesh_or_throw(lm.mesh, spec + "@" + std::to_string(lod));
    lod_record = {{"source", spec}, {"target_vertices", lod}, {"vertices", r.mesh.num_vertices()}};
  }
  return lm.mesh;
}

int cmd_distortion(const std::string& spec, const std::string& prefix, const std::string& init,
                   const std::string& solver, int lod, int size) {
  json lod_record = nullptr;
  const TriMesh mesh = prepared_mesh(spec, lod, lod_record);
  ParamRequest req;
  req.init = parse_init_method(init);
  req.solver = solver;
  req.solver_options.keep_trace = false;
  const std::string load_before = load_average();
  const ParamRun run = run_param(mesh, req);
  // The map shown: the solve's end, or the start itself where no solve ran (a folded start).
  const Points& X = run.solve.X.rows() == mesh.num_vertices() ? run.solve.X : run.init.X;
  if (X.rows() != mesh.num_vertices()) {
    std::cerr << "sm_figures: " << spec << ": no map to draw (" << run.init.message << ")\n";
    return 3;
  }
  const Eigen::MatrixX2d sv = face_singular_values(mesh, X);
  constexpr double kMaxRatio = 4;  // the colour scale's top: sigma1/sigma2 >= 4 is red
  std::vector<Rgb> colours(mesh.num_faces());
  int folded = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = X.row(mesh.F(f, 0)), b = X.row(mesh.F(f, 1)), c = X.row(mesh.F(f, 2));
    if (a.dot(b.cross(c)) <= 0) {
      colours[f] = {1.0f, 0.0f, 1.0f};
      ++folded;
    } else {
      colours[f] = sv(f, 1) > 0 ? ramp(std::log(sv(f, 0) / sv(f, 1)) / std::log(kMaxRatio)) : Rgb{0.5f, 0.5f, 0.5f};
    }
  }
  const std::array<double, 3> view = {0.35, 0.3, 1.0};
  render_faces(X, mesh.F, colours, prefix + ".sphere.png", size, view);
  render_faces(mesh.V, mesh.F, colours, prefix + ".mesh.png", size, view);
  json rec = {{"kind", "figure_distortion"},
              {"mesh", spec},
              {"lod", lod_record},
              {"vertices", mesh.num_vertices()},
              {"faces", mesh.num_faces()},
              {"init_requested", init},
              {"init", to_string(run.init.method)},
              {"init_iterations", run.init.iterations},
              {"solver", solver},
              {"status", to_string(run.solve.status)},
              {"iterations", run.solve.iterations},
              {"valid", run.valid},
              {"folded_faces", folded},
              {"objective", run.solve.final_objective},
              {"distortion", distortion_json(map_distortion(mesh, X))},
              {"colour_scale", {{"quantity", "sigma1/sigma2"}, {"min", 1}, {"max", kMaxRatio}, {"log", true}}},
              {"images", {prefix + ".sphere.png", prefix + ".mesh.png"}},
              {"size", size},
              {"load_average_before", load_before},
              {"identity", run_identity()}};
  for (auto& p : rec["images"]) p = fs::path(p.get<std::string>()).filename().string();
  write_json_file(prefix + ".json", rec);
  std::cerr << "sm_figures: " << spec << " (" << init << ", " << solver << "): conformal distortion mean "
            << map_distortion(mesh, X).conformal_mean << ", " << folded << " folded face(s); " << prefix
            << ".{sphere,mesh}.png\n";
  return 0;
}

int cmd_features(const std::string& spec_a, const std::string& spec_b, const std::string& prefix, int lod, int size) {
  static const Rgb palette[12] = {{0.90f, 0.10f, 0.29f}, {0.24f, 0.71f, 0.29f}, {1.00f, 0.88f, 0.10f},
                                  {0.00f, 0.51f, 0.78f}, {0.96f, 0.51f, 0.19f}, {0.57f, 0.12f, 0.71f},
                                  {0.27f, 0.94f, 0.94f}, {0.94f, 0.20f, 0.90f}, {0.82f, 0.96f, 0.24f},
                                  {0.98f, 0.75f, 0.83f}, {0.00f, 0.50f, 0.50f}, {0.67f, 0.43f, 0.16f}};
  const Rgb grey = {0.72f, 0.72f, 0.72f}, dark = {0.08f, 0.08f, 0.08f};
  json lod_a = nullptr, lod_b = nullptr;
  const TriMesh a = prepared_mesh(spec_a, lod, lod_a);
  const features::ModelFeatures fa = features::analyse_features(a);
  const std::array<double, 3> view = {0.35, 0.3, 1.0};
  // Faces with a feature point as a corner are drawn dark (the points themselves are vertices).
  auto colour = [&](const TriMesh& m, const features::ModelFeatures& f, const std::vector<int>& region_colour,
                    const std::vector<int>& points) {
    std::vector<char> is_point(m.num_vertices(), 0);
    for (int v : points) is_point[v] = 1;
    std::vector<Rgb> c(m.num_faces());
    for (int k = 0; k < m.num_faces(); ++k) {
      const int r = f.regions.face_region[k];
      const int pc = r >= 0 && r < static_cast<int>(region_colour.size()) ? region_colour[r] : -1;
      c[k] = pc < 0 ? grey : palette[pc % 12];
      if (is_point[m.F(k, 0)] || is_point[m.F(k, 1)] || is_point[m.F(k, 2)]) c[k] = dark;
    }
    return c;
  };
  json rec = {{"kind", spec_b.empty() ? "figure_features" : "figure_feature_pairs"},
              {"a",
               {{"mesh", spec_a},
                {"lod", lod_a},
                {"vertices", a.num_vertices()},
                {"regions", fa.regions.regions.size()},
                {"feature_points", fa.regions.feature_points.size()}}},
              {"size", size},
              {"load_average_before", load_average()},
              {"identity", run_identity()}};
  if (spec_b.empty()) {
    std::vector<int> rc(fa.regions.regions.size());
    for (size_t r = 0; r < rc.size(); ++r) rc[r] = static_cast<int>(r);
    render_faces(a.V, a.F, colour(a, fa, rc, fa.regions.feature_points), prefix + ".a.png", size, view);
    rec["images"] = {fs::path(prefix + ".a.png").filename().string()};
  } else {
    const TriMesh b = prepared_mesh(spec_b, lod, lod_b);
    const features::ModelFeatures fb = features::analyse_features(b);
    const features::FeatureMatch match = features::match_features(a, fa, b, fb);
    std::vector<int> rca(fa.regions.regions.size(), -1), rcb(fb.regions.regions.size(), -1);
    for (size_t k = 0; k < match.regions.size(); ++k) {
      rca[match.regions[k].a] = static_cast<int>(k);
      rcb[match.regions[k].b] = static_cast<int>(k);
    }
    std::vector<int> pa, pb;
    for (const auto& p : match.points) pa.push_back(p.vertex_a), pb.push_back(p.vertex_b);
    render_faces(a.V, a.F, colour(a, fa, rca, pa), prefix + ".a.png", size, view);
    render_faces(b.V, b.F, colour(b, fb, rcb, pb), prefix + ".b.png", size, view);
    rec["b"] = {{"mesh", spec_b},
                {"lod", lod_b},
                {"vertices", b.num_vertices()},
                {"regions", fb.regions.regions.size()},
                {"feature_points", fb.regions.feature_points.size()}};
    rec["matched_regions"] = match.regions.size();
    rec["point_pairs"] = match.points.size();
    rec["alignment"] = match.alignment;
    rec["images"] = {fs::path(prefix + ".a.png").filename().string(), fs::path(prefix + ".b.png").filename().string()};
  }
  write_json_file(prefix + ".json", rec);
  std::cerr << "sm_figures: features of " << spec_a << (spec_b.empty() ? "" : " and " + spec_b) << ": " << prefix
            << ".*.png\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sm_figures: the report's pictures, rendered headless by the shared shader"};
  app.require_subcommand(1);
  std::string mesh, mesh_b, prefix, init = "laplace", solver = "newton";
  int lod = 0, size = 320;
  auto* dist = app.add_subcommand("distortion", "a map coloured by conformal distortion, on the sphere and the mesh");
  dist->add_option("MESH", mesh, "mesh file or gen: spec")->required();
  dist->add_option("-o", prefix, "output prefix: PREFIX.sphere.png, PREFIX.mesh.png, PREFIX.json")->required();
  dist->add_option("--init", init, "start")
      ->check(CLI::IsMember({"laplace", "barycentric", "tutte", "auto", "multilevel"}))
      ->capture_default_str();
  dist->add_option("--solver", solver, "back-end, or none (the start itself)")->capture_default_str();
  auto* feat = app.add_subcommand("features", "feature regions of A, or matched region pairs of A and B");
  feat->add_option("A", mesh, "mesh file or gen: spec")->required();
  feat->add_option("B", mesh_b, "second mesh: matched pairs");
  feat->add_option("-o", prefix, "output prefix: PREFIX.a.png [PREFIX.b.png], PREFIX.json")->required();
  for (auto* c : {dist, feat}) {
    c->add_option("--lod", lod, "decimate to this many vertices first")->check(CLI::Range(4, 10000000));
    c->add_option("--size", size, "image width = height in pixels")->check(CLI::Range(16, 4096))->capture_default_str();
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 1;
  }
  try {
    check_output_file(prefix + ".json");
  } catch (const IOError& e) {
    std::cerr << "sm_figures: " << e.what() << "\n";
    return 4;
  }
  try {
    if (*dist) return cmd_distortion(mesh, prefix, init, solver, lod, size);
    return cmd_features(mesh, mesh_b, prefix, lod, size);
  } catch (const InputError& e) {
    std::cerr << "sm_figures: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "sm_figures: " << e.what() << "\n";
    return 1;
  } catch (const IOError& e) {
    std::cerr << "sm_figures: " << e.what() << "\n";
    return 4;
  } catch (const std::exception& e) {
    std::cerr << "sm_figures: " << e.what() << "\n";
    return 5;
  }
}
