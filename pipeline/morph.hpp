#pragma once
// The morph pipeline (paper Section 4, Figure 2): certified spherical maps of two meshes, their
// overlay (merged topology with positions on both shapes), and the outputs a user watches or opens
// elsewhere: merged_a.obj / merged_b.obj (with A's / B's colours and texture coordinates when the
// inputs have them: merged_X.mtl and texture_X.png beside), the vertex correspondence a_on_b.csv /
// b_on_a.csv, morph.glb (one morph target), sphere_a.glb / sphere_b.glb (each mesh on its spherical
// map, the mesh itself as the morph target), viewer.html (the interactive three.js page with those
// three inlined; only when the build has the viewer template), frames/frame_NNNN.png rendered
// headless by the shared GLSL program, morph.gif, and stats.json.
//
// Output discipline: everything is written into a staging directory inside DIR first and moved into
// place only when all of it succeeded, stats.json last (its presence marks a complete morph); on any
// failure the staging directory is removed and DIR holds no new or stale morph outputs. The staging
// directories of morphs killed before they could remove theirs are removed by the next morph into DIR.
#include <nlohmann/json.hpp>
#include <string>

#include "feature_stage.hpp"
#include "overlay.hpp"
#include "pipeline.hpp"
#include "render.hpp"

namespace sm {

struct MorphRequest {
  ParamRequest param;              ///< how each mesh is mapped when no precomputed map is given
  std::string sphere_a, sphere_b;  ///< optional precomputed maps (mesh files: the mesh's vertex order and faces)
  OverlayOptions overlay;
  RenderOptions render;
  bool render_frames = true;       ///< frames/ (and the GIF) through OSMesa
  bool make_gif = true;            ///< morph.gif from the frames (ImageMagick)
  bool write_viewer = true;        ///< viewer.html, when the build has the viewer template (render/viewer_page.hpp)
  FeatureRequest features;         ///< feature pairs and the guided re-optimization of B's map (default: none)
};

/// One side of the morph: the checked mesh and its certified spherical map.
struct MorphSide {
  std::string path;
  LoadedMesh input;
  Points sphere;                   ///< certified map, #V x 3
  Certificate certificate;
  std::string source;              ///< "param" (computed here) or the map file
  bool has_run = false;
  ParamRun run;                    ///< the param run when source == "param"
  double time_load_s = 0, time_map_s = 0;
};

struct MorphRun {
  MorphSide a, b;
  OverlayResult overlay;
  MergedAttributes attributes;     ///< A's and B's colours / textures on the merged mesh (empty when neither has any)
  RenderStats render;
  FeatureStageRun features;        ///< the feature stage (B's map above is its result when enabled)
  double time_features_s = 0;
  double time_overlay_s = 0, time_export_s = 0, time_render_s = 0, time_total_s = 0;
  bool viewer_written = false;     ///< viewer.html was written
  size_t viewer_bytes = 0;         ///< its size
  std::string viewer_note;         ///< why it was not, when it was requested (the build has no template)
  double time_viewer_s = 0;
  std::vector<std::string> warnings;  ///< e.g. a map from a solve that stopped at a limit
};

/// Reads a spherical map file for a checked mesh: same vertex count and the same faces (the file as
/// written by `spheremorph param -o`). Throws InputError naming the file and the mismatch.
Points read_sphere_map(const std::string& sphere_path, const TriMesh& mesh, const std::string& mesh_path);

/// Loads and checks a mesh (no map yet). Throws InputError.
MorphSide load_morph_side(const std::string& mesh_path);

/// Gives a loaded side its certified map: read from sphere_path, or computed by run_param.
/// Throws InputError (map file not matching or not certified) or SolveError (no valid map).
void map_morph_side(MorphSide& side, const std::string& sphere_path, const ParamRequest& param);

/// Loads and checks a mesh and gives it a certified map (from the file, or by run_param).
/// Throws InputError (bad mesh, map file not matching or not certified) or SolveError (no valid map).
MorphSide prepare_morph_side(const std::string& mesh_path, const std::string& sphere_path, const ParamRequest& param);

/// Maps both meshes, overlays them and writes every output into dir (see the file comment).
/// Throws InputError, SolveError, IOError.
MorphRun run_morph(const std::string& path_a, const std::string& path_b, const std::string& dir,
                   const MorphRequest& request);

/// The stats.json record of a morph run.
nlohmann::json morph_stats(const MorphRun& run, const MorphRequest& request);

}  // namespace sm
