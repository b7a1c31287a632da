#pragma once
// Outputs a user watches or opens elsewhere for a morph between two shapes on the same faces
// (the overlay's merged mesh, positioned on A and on B):
// - render_morph_frames(): PNG frames rendered headless through OSMesa (Mesa's software GL) by one
//   GLSL program (render/shaders/, embedded at build time) that blends the two shapes by t;
// - make_gif(): an animated GIF of those frames (ImageMagick's `convert`, run as a program);
// - write_morph_glb(): glTF 2.0 binary with A as the base and B - A as one morph target, which
//   glTF viewers and Blender play;
// - viewer_page.hpp: the interactive viewer page (three.js) with those glTF files inlined.
#include <array>
#include <memory>
#include <string>

#include "attributes.hpp"
#include "mesh.hpp"

namespace sm {

struct RenderOptions {
  int width = 512, height = 512;  ///< frame size in pixels (1 .. 16384, and OSMesa's maximum)
  int frames = 30;                ///< frames from t=0 to t=1 inclusive (2 .. 10000)
  /// Multisample anti-aliasing samples per pixel (0 or 1: off). -1: automatic, 4 up to 512 x 512
  /// pixels and off above, since llvmpipe's MSAA costs 2-3x per frame (results/bench_render.json).
  int samples = -1;
  std::array<float, 3> background = {1.0f, 1.0f, 1.0f};       ///< clear colour, RGB 0..1
  std::array<float, 3> colour = {0.55f, 0.68f, 0.85f};        ///< surface albedo, RGB 0..1
  std::array<double, 3> view_direction = {0.35, 0.3, 1.0};    ///< from the shapes' centre towards the camera (world)
  std::array<double, 3> up = {0.0, 1.0, 0.0};                 ///< world direction shown upwards
  std::array<float, 3> light_direction = {-0.35f, 0.55f, 0.75f};  ///< towards the light, eye space (x right, y up, z to viewer)
  float ambient = 0.22f, diffuse = 0.78f, specular = 0.18f, shininess = 48.0f;  ///< lighting weights
  double field_of_view_deg = 30.0;  ///< full opening angle of the narrower image side
  double margin = 1.05;             ///< bounding sphere radius is scaled by this when framing
};

struct RenderStats {
  int frames = 0;            ///< frames written
  double time_s = 0;         ///< wall time of the frame loop (draw, finish, PNG encode and write), setup excluded
  double fps = 0;            ///< frames / time_s
  std::string gl_renderer, gl_version;  ///< GL_RENDERER and GL_VERSION of the OSMesa context
  int samples = 0;           ///< MSAA samples actually used (options.samples clamped to GL_MAX_SAMPLES; 0: off)
  double time_setup_s = 0;   ///< context, shader compile/link and vertex upload (not in time_s)
  double time_draw_s = 0;    ///< summed over frames: draw + glFinish (image complete in our buffer)
  double time_png_s = 0;     ///< summed over frames: PNG encode, write, rename (on a worker thread, overlapping the next draw)
};

/// The two shapes of a morph on one set of faces, with what their surfaces look like, one value per
/// vertex (the form the GPU and glTF take: a vertex on a texture seam is split, see morph_surface).
/// At t the frame shows mix(pos_a, pos_b, t) coloured mix(look_a, look_b, t), where a side's look
/// is its colour times its texture sample at its coordinates, whichever it has; a side with
/// neither takes RenderOptions::colour (white under a texture of its own).
struct MorphSurface {
  Faces F;
  Points pos_a, pos_b;
  Points nrm_a, nrm_b;            ///< unit vertex normals; empty: computed from F and the positions
  Colours colour_a, colour_b;     ///< #V x 4 or empty
  TexCoords uv_a, uv_b;           ///< #V x 2 (OBJ convention, v up) or empty
  std::shared_ptr<const Image> texture_a, texture_b;  ///< used with uv_a / uv_b
  bool has_look() const { return colour_a.rows() || colour_b.rows() || uv_a.rows() || uv_b.rows(); }
};

/// The morph surface of a merged mesh: F with positions pos_a / pos_b and the attributes carried
/// onto it (overlay.hpp: carry_attributes). Vertices are split where A's or B's texture
/// coordinates differ between the corners of one vertex (a seam); the normals are nrm_a / nrm_b
/// when given (e.g. the inputs' own normals carried onto the merged vertices, overlay.hpp:
/// carry_vertex_values), else those of the unsplit mesh, so a seam shows no shading crease.
/// Without attributes or normals the result is F and the positions as they are.
MorphSurface morph_surface(const Faces& F, const Points& pos_a, const Points& pos_b, const SurfaceAttributes& a = {},
                           const SurfaceAttributes& b = {}, const Points& nrm_a = {}, const Points& nrm_b = {});

/// Renders frames_dir/frame_0000.png ... for t = k/(frames-1). pos_a/pos_b: #V x 3 on the same faces F.
/// One camera frames the bounding sphere of A and B together for every frame. frames_dir is created
/// if missing; older frame_NNNN.png files there with NNNN >= options.frames are removed, so the
/// directory holds exactly this animation. Each PNG (8-bit RGB, top row first) is written to a
/// temporary name and renamed into place.
/// Throws InputError (shapes or options unusable), IOError (naming the path that could not be
/// written) and std::runtime_error (no OSMesa context, or the shader did not compile or link: the
/// message carries the GL info log).
RenderStats render_morph_frames(const Faces& F, const Points& pos_a, const Points& pos_b,
                                const std::string& frames_dir, const RenderOptions& options = {});
/// The same for a surface with colours or textures (MorphSurface).
RenderStats render_morph_frames(const MorphSurface& surface, const std::string& frames_dir, const RenderOptions& options = {});

/// glTF 2.0 binary with base = A, one morph target = B - A (positions and normals), uint32
/// indices, default weights [0], target name "B" (mesh.extras.targetNames) and an animation
/// "morph" of the weight 0 -> 1 -> 0 over 4 s, so viewers that play animations show the morph.
/// Written to a temporary name beside path and renamed. Throws InputError, IOError.
void write_morph_glb(const std::string& path, const Faces& F, const Points& pos_a, const Points& pos_b);
/// The same for a surface with a look: its colour (texture samples times vertex colours, per
/// vertex) as COLOR_0 (float RGBA) of the base and look_b - look_a as the morph target's COLOR_0, so
/// viewers that morph colours (three.js) blend it with the shape; texture coordinates as
/// TEXCOORD_0 (A) and TEXCOORD_1 (B) in glTF's convention (v down).
void write_morph_glb(const std::string& path, const MorphSurface& surface);

/// Per-vertex colour of one side of a surface at its vertices (what COLOR_0 holds): colour times
/// texture sample (bilinear), or `fallback` where the side has neither.
Colours baked_colours(const MorphSurface& surface, bool side_b, const std::array<float, 3>& fallback);

/// Writes an image as an 8-bit RGBA PNG, through a temporary file renamed into place. Throws IOError.
void write_png(const std::string& path, const Image& image);

/// The bytes of that glTF binary. name names its mesh, node, scene, material and animation,
/// target_name its morph target (mesh.extras.targetNames); a spherical map's file is the mesh's
/// faces on the map with the mesh as the target (morph_glb(F, sphere, V, "sphere_a", "A")).
/// Throws InputError.
std::string morph_glb(const Faces& F, const Points& pos_a, const Points& pos_b, const std::string& name = "morph",
                      const std::string& target_name = "B");
/// The same for a surface with a look (write_morph_glb(path, surface)).
std::string morph_glb(const MorphSurface& surface, const std::string& name = "morph", const std::string& target_name = "B");

/// Animated GIF from frames_dir/frame_*.png (in frame-number order, looping) with ImageMagick.
/// Throws InputError when there are no frames, IOError naming gif_path when `convert` is missing
/// (the message says which package to install) or fails (the message carries its output).
void make_gif(const std::string& frames_dir, const std::string& gif_path, int delay_centiseconds = 4);

/// Area-weighted vertex normals (unit). A vertex whose faces all have zero area gets the direction
/// from the vertices' mean to it (or +z), so the result is always finite and unit.
Points vertex_normals(const Points& V, const Faces& F);

}  // namespace sm
