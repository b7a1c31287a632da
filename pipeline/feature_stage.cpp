#include "feature_stage.hpp"

#include <algorithm>
#include <cstdio>

#include "atomic_file.hpp"
#include "errors.hpp"
#include "timing.hpp"

namespace sm {

const char* to_string(FeatureSource s) {
  switch (s) {
    case FeatureSource::None: return "none";
    case FeatureSource::Auto: return "auto";
    case FeatureSource::Landmarks: return "landmarks";
    case FeatureSource::Both: return "both";
  }
  return "?";
}

FeatureSource parse_feature_source(const std::string& s) {
  if (s == "none") return FeatureSource::None;
  if (s == "auto") return FeatureSource::Auto;
  if (s == "landmarks") return FeatureSource::Landmarks;
  if (s == "both") return FeatureSource::Both;
  throw std::invalid_argument("unknown --features '" + s + "' (none, auto, landmarks or both)");
}

int min_pairs(features::GuidedMode mode) { return mode == features::GuidedMode::Elastic ? 1 : 2; }

FeatureStageRun run_feature_stage(const TriMesh& a, const Points& sphere_a, const TriMesh& b, const Points& sphere_b,
                                  const FeatureRequest& req, const std::vector<features::Landmark>& landmarks) {
  FeatureStageRun run;
  run.source = req.source;
  if (req.source == FeatureSource::None) return run;
  run.landmarks = landmarks;
  run.pairs = landmarks;
  if (req.source == FeatureSource::Auto || req.source == FeatureSource::Both) {
    const auto t0 = std::chrono::steady_clock::now();
    run.a = features::analyse_features(a, req.detect);
    run.b = features::analyse_features(b, req.detect);
    run.time_detect_s = seconds_since(t0);
    const auto t1 = std::chrono::steady_clock::now();
    run.match = features::match_features(a, run.a, b, run.b, req.match);
    run.time_match_s = seconds_since(t1);
    run.has_auto = true;
    std::vector<char> used_a(a.num_vertices(), 0), used_b(b.num_vertices(), 0);
    for (const auto& p : landmarks) used_a[p.a] = used_b[p.b] = 1;
    for (const auto& p : run.match.points) {
      if (used_a[p.vertex_a] || used_b[p.vertex_b]) continue;  // a landmark wins over an automatic pair
      used_a[p.vertex_a] = used_b[p.vertex_b] = 1;
      run.pairs.push_back({p.vertex_a, p.vertex_b});
      ++run.auto_pairs_used;
    }
  }
  const int need = min_pairs(req.guided.mode);
  if (static_cast<int>(run.pairs.size()) < need) {
    const std::string why = "the feature stage found " + std::to_string(run.pairs.size()) + " feature pairs (" +
                            std::to_string(run.a.regions.regions.size()) + " and " +
                            std::to_string(run.b.regions.regions.size()) + " regions), the " +
                            features::to_string(req.guided.mode) + " mode needs " + std::to_string(need);
    if (req.source != FeatureSource::Auto) throw InputError(why);
    run.note = why + ": morph without features";
    return run;
  }
  const auto t2 = std::chrono::steady_clock::now();
  run.guided = features::guide_sphere_map(b, sphere_b, sphere_a, run.pairs, req.guided,
                                          static_cast<int>(run.landmarks.size()));
  run.time_guided_s = seconds_since(t2);
  if (!run.guided.valid)
    throw SolveError("the feature-guided map of B is not a valid map (" + run.guided.message + "):\n" +
                     run.guided.certificate.report());
  run.enabled = true;
  return run;
}

nlohmann::json model_features_json(const TriMesh& mesh, const features::ModelFeatures& f) {
  nlohmann::json regions = nlohmann::json::array();
  double total = 0;
  for (const auto& r : f.regions.regions) total += r.area;
  for (size_t i = 0; i < f.regions.regions.size(); ++i) {
    const auto& r = f.regions.regions[i];
    regions.push_back({{"id", i},
                       {"faces", r.faces},
                       {"area_fraction", r.area / total},
                       {"centroid", {r.centroid.x(), r.centroid.y(), r.centroid.z()}},
                       {"centre_vertex", r.centre_vertex},
                       {"tip_vertex", r.tip_vertex},
                       {"degree", f.graph.degree[i]},
                       {"min_intensity", r.min_intensity},
                       {"mean_intensity", r.mean_intensity}});
  }
  nlohmann::json edges = nlohmann::json::array();
  for (const auto& e : f.graph.edges)
    edges.push_back({{"a", e.a}, {"b", e.b}, {"geodesic", e.geodesic}, {"shared_boundary", e.shared_boundary}, {"kept", e.kept}});
  return {{"vertices", mesh.num_vertices()},
          {"faces", mesh.num_faces()},
          {"intensity", {{"max_relative", f.concavity.relative.maxCoeff()},
                         {"mean_relative", f.concavity.relative.mean()},
                         {"scale_sqrt_area", f.concavity.scale},
                         {"hull_vertices", f.concavity.hull_vertices},
                         {"hull_facets", f.concavity.hull_facets}}},
          {"regions", regions},
          {"sweep_minima", f.regions.minima},
          {"merged_by_persistence", f.regions.merged_by_persistence},
          {"merged_small", f.regions.merged_small},
          {"graph", {{"edges", edges}, {"removed", f.graph.removed}, {"median_geodesic", f.graph.median_geodesic},
                     {"geodesics", "Dijkstra on mesh edges between region centre vertices"}}},
          {"feature_points", f.regions.feature_points},
          {"times_s", {{"concavity", f.concavity.time_s}, {"regions", f.regions.time_s}, {"graph", f.graph.time_s},
                       {"total", f.time_s}}}};
}

nlohmann::json feature_stage_json(const FeatureStageRun& run, const FeatureRequest& req) {
  nlohmann::json j = {{"source", to_string(run.source)}, {"enabled", run.enabled}, {"note", run.note}};
  if (run.source == FeatureSource::None) return j;
  j["mode"] = features::to_string(req.guided.mode);
  j["landmarks_file"] = req.landmarks_path;
  j["landmark_pairs"] = run.landmarks.size();
  if (run.has_auto) {
    j["regions_a"] = run.a.regions.regions.size();
    j["regions_b"] = run.b.regions.regions.size();
    j["feature_points_a"] = run.a.regions.feature_points.size();
    j["feature_points_b"] = run.b.regions.feature_points.size();
    j["region_pairs"] = run.match.regions.size();
    j["alignment"] = run.match.alignment;
    j["auto_pairs"] = run.match.points.size();
    j["auto_pairs_used"] = run.auto_pairs_used;
  }
  nlohmann::json pairs = nlohmann::json::array();
  for (size_t k = 0; k < run.pairs.size(); ++k)
    pairs.push_back({{"a", run.pairs[k].a}, {"b", run.pairs[k].b}, {"source", k < run.landmarks.size() ? "landmark" : "auto"}});
  j["pairs"] = pairs;
  j["num_pairs"] = run.pairs.size();
  j["outliers_dropped"] = run.guided.outliers.size();
  j["times_s"] = {{"detect", run.time_detect_s}, {"match", run.time_match_s}, {"guided", run.time_guided_s}};
  if (!run.enabled) return j;
  const auto& g = run.guided;
  j["residual_rad"] = {{"before", g.residual_before}, {"before_max", g.residual_before_max},
                       {"rotated", g.residual_rotated}, {"rotated_max", g.residual_rotated_max},
                       {"after", g.residual_after}, {"after_max", g.residual_after_max}};
  const Eigen::Matrix3d& R = g.rotation;
  j["rotation"] = {{R(0, 0), R(0, 1), R(0, 2)}, {R(1, 0), R(1, 1), R(1, 2)}, {R(2, 0), R(2, 1), R(2, 2)}};
  j["time_rotation_s"] = g.time_rotation_s;
  if (g.solved) {
    j["solve"] = {{"solver", g.solve.backend}, {"status", to_string(g.solve.status)},
                  {"native_status", g.solve.native_status}, {"iterations", g.solve.iterations},
                  {"constraints", g.constraints}, {"objective", g.solve.final_objective},
                  {"time_s", g.solve.time_s}, {"end_state", to_string(g.solve.end_state)}};
    if (req.guided.mode == features::GuidedMode::Paper)
      j["paper_check"] = {{"rotation_disagreement_rad", g.rotation_disagreement}, {"rigidity_error", g.rigidity_error},
                          {"edge_band", req.guided.edge_band}};
  }
  j["certificate_min_det"] = g.certificate.min_det;
  return j;
}

void write_features_ply(const std::string& path, const TriMesh& mesh, const features::ModelFeatures& f) {
  static const unsigned char palette[12][3] = {{230, 25, 75},  {60, 180, 75},  {255, 225, 25}, {0, 130, 200},
                                               {245, 130, 48}, {145, 30, 180}, {70, 240, 240}, {240, 50, 230},
                                               {210, 245, 60}, {250, 190, 212}, {0, 128, 128}, {170, 110, 40}};
  std::vector<char> is_point(mesh.num_vertices(), 0);
  for (int v : f.regions.feature_points) is_point[v] = 1;
  write_file_atomically(path, [&](std::FILE* out) {
    bool ok = std::fprintf(out,
                           "ply\nformat ascii 1.0\ncomment spheremorph features: face colour = region, red vertex = "
                           "feature point\nelement vertex %d\nproperty double x\nproperty double y\nproperty double z\n"
                           "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float quality\n"
                           "element face %d\nproperty list uchar int vertex_indices\nproperty int region\n"
                           "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
                           mesh.num_vertices(), mesh.num_faces()) > 0;
    for (int v = 0; v < mesh.num_vertices() && ok; ++v) {
      const int c = is_point[v] ? 255 : 128, g = is_point[v] ? 0 : 128;
      ok = std::fprintf(out, "%.17g %.17g %.17g %d %d %d %.9g\n", mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2), c, g, g,
                        f.concavity.relative[v]) > 0;
    }
    for (int k = 0; k < mesh.num_faces() && ok; ++k) {
      const int r = f.regions.face_region[k];
      const unsigned char* p = palette[r % 12];
      ok = std::fprintf(out, "3 %d %d %d %d %d %d %d\n", mesh.F(k, 0), mesh.F(k, 1), mesh.F(k, 2), r, p[0], p[1], p[2]) > 0;
    }
    return ok;
  });
}

}  // namespace sm
