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
#include <string>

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

/// glTF 2.0 binary with base = A, one morph target = B - A (positions and normals), uint32
/// indices, default weights [0], target name "B" (mesh.extras.targetNames) and an animation
/// "morph" of the weight 0 -> 1 -> 0 over 4 s, so viewers that play animations show the morph.
/// Written to a temporary name beside path and renamed. Throws InputError, IOError.
void write_morph_glb(const std::string& path, const Faces& F, const Points& pos_a, const Points& pos_b);

/// The bytes of that glTF binary. name names its mesh, node, scene, material and animation,
/// target_name its morph target (mesh.extras.targetNames); a spherical map's file is the mesh's
/// faces on the map with the mesh as the target (morph_glb(F, sphere, V, "sphere_a", "A")).
/// Throws InputError.
std::string morph_glb(const Faces& F, const Points& pos_a, const Points& pos_b, const std::string& name = "morph",
                      const std::string& target_name = "B");

/// Animated GIF from frames_dir/frame_*.png (in frame-number order, looping) with ImageMagick.
/// Throws InputError when there are no frames, IOError naming gif_path when `convert` is missing
/// (the message says which package to install) or fails (the message carries its output).
void make_gif(const std::string& frames_dir, const std::string& gif_path, int delay_centiseconds = 4);

/// Area-weighted vertex normals (unit). A vertex whose faces all have zero area gets the direction
/// from the vertices' mean to it (or +z), so the result is always finite and unit.
Points vertex_normals(const Points& V, const Faces& F);

}  // namespace sm
