#pragma once
// The feature stage of a morph (paper Section 5, Figure 8) as one pipeline step: automatic
// feature pairs (concavity intensity, regions, graphs, matching) and/or user landmarks, then the
// feature-guided re-optimization of B's map, ending on the certificate. Also the inspection
// outputs of `spheremorph features` (a PLY with the regions as face colours and the feature
// points as vertex colours, and a JSON record).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "guided.hpp"
#include "matching.hpp"

namespace sm {

enum class FeatureSource { None, Auto, Landmarks, Both };
const char* to_string(FeatureSource s);
/// "none" | "auto" | "landmarks" | "both"; throws std::invalid_argument otherwise.
FeatureSource parse_feature_source(const std::string& s);

struct FeatureRequest {
  FeatureSource source = FeatureSource::None;
  std::string landmarks_path;            ///< for Landmarks / Both
  features::FeatureOptions detect;
  features::MatchOptions match;
  features::GuidedOptions guided;
};

/// Pairs a guided mode needs at least: 2 for a rotation (rotation, paper), 1 for elastic.
int min_pairs(features::GuidedMode mode);

struct FeatureStageRun {
  bool enabled = false;                  ///< the stage ran and changed B's map
  FeatureSource source = FeatureSource::None;
  bool has_auto = false;
  features::ModelFeatures a, b;          ///< when source is Auto / Both
  features::FeatureMatch match;
  std::vector<features::Landmark> landmarks;  ///< read from the file
  std::vector<features::Landmark> pairs;      ///< used: landmarks first, then automatic pairs on unused vertices
  int auto_pairs_used = 0;
  features::GuidedResult guided;
  std::string note;                      ///< e.g. "no feature pairs found: morph without features"
  double time_detect_s = 0, time_match_s = 0, time_guided_s = 0;
};

/// Runs the stage for meshes a, b with certified maps sphere_a, sphere_b. `landmarks` are the
/// file's pairs (already read and checked). When no pair results: with source Auto the stage is
/// skipped (enabled = false, note says why); otherwise throws InputError. Throws SolveError when
/// the guided map is not certified valid.
FeatureStageRun run_feature_stage(const TriMesh& a, const Points& sphere_a, const TriMesh& b, const Points& sphere_b,
                                  const FeatureRequest& request, const std::vector<features::Landmark>& landmarks);

/// The `features` object of a morph's stats.json.
nlohmann::json feature_stage_json(const FeatureStageRun& run, const FeatureRequest& request);

/// The JSON record of one model's features (regions, graph, points, intensity statistics, times).
nlohmann::json model_features_json(const TriMesh& mesh, const features::ModelFeatures& f);

/// ASCII PLY of the mesh with a colour per face (its region; a fixed palette) and per vertex
/// (feature points red, others grey), written atomically. Throws IOError.
void write_features_ply(const std::string& path, const TriMesh& mesh, const features::ModelFeatures& f);

}  // namespace sm
