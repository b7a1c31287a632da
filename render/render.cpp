// Headless morph frames: one OSMesa context, one GLSL program, one set of vertex buffers holding
// both shapes; each frame sets the uniform t, draws, and writes a PNG.
//
// Maths.
// Blend (in the vertex shader, render/shaders/morph.vert):
//   p(t) = mix(a, b, t) = (1 - t) a + t b,   n(t) = normalize(mix(n_a, n_b, t)),   t_k = k / (N - 1).
// Vertex normals (vertex_normals): n_v = normalize(sum over faces f at v of (x1 - x0) x (x2 - x0)),
//   the cross product being 2 area(f) times f's unit normal, i.e. area weighting.
// Framing, fixed for all frames: c = centre of the axis-aligned box of A and B together,
//   r = max_i |p_i - c| over both shapes (a bounding sphere of every p(t), since the ball is convex
//   and p(t) lies on the segment a b), R = margin * r. The camera looks at c from
//   eye = c + d w, w = normalize(view_direction), d = R / sin(phi / 2), phi the field of view of the
//   narrower image side, so the sphere touches the view cone; near = d - R, far = d + R (with slack).
// Projection (gluPerspective): f = 1 / tan(phi_y / 2), with phi_y = phi when width >= height, else
//   tan(phi_y / 2) = tan(phi / 2) * height / width so that the horizontal angle is phi.
#include "render.hpp"

// No GL_GLEXT_PROTOTYPES: entry points beyond GL 1.1 come from OSMesaGetProcAddress below.
#include <Eigen/Geometry>
#include <GL/osmesa.h>
#include <GL/glext.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <future>
#include <memory>
#include <system_error>
#include <vector>

#include "atomic_file.hpp"
#include "errors.hpp"
#include "morph_shaders.hpp"
#include "render_internal.hpp"
#include "timing.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SM_RENDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SM_RENDER_ASAN 1
#endif
#endif
#ifdef SM_RENDER_ASAN
// Mesa's OSMesa (22.3) keeps what it allocates for each OSMesaMakeCurrent in global state that is
// never freed (about 200 bytes per call, nothing per frame), so LeakSanitizer would fail every
// program that renders. Sanitizer builds only: suppress leaks allocated from inside libOSMesa;
// leaks with no libOSMesa frame on their allocation stack are still reported.
extern "C" const char* __lsan_default_suppressions() { return "leak:libOSMesa.so\n"; }
#endif

namespace sm {

namespace render_detail {

void check_morph_input(const Faces& F, const Points& pos_a, const Points& pos_b, const std::string& what) {
  if (F.rows() == 0) throw InputError(what + ": the mesh has no faces");
  if (pos_a.rows() != pos_b.rows())
    throw InputError(what + ": shape A has " + std::to_string(pos_a.rows()) + " vertices, shape B " +
                     std::to_string(pos_b.rows()) + " (they must share one vertex order)");
  const Eigen::Index nv = pos_a.rows();
  for (Eigen::Index k = 0; k < F.rows(); ++k)
    for (int j = 0; j < 3; ++j)
      if (F(k, j) < 0 || F(k, j) >= nv)
        throw InputError(what + ": face " + std::to_string(k) + " refers to vertex " + std::to_string(F(k, j)) +
                         ", out of range (0.." + std::to_string(nv - 1) + ")");
  if (!pos_a.allFinite() || !pos_b.allFinite()) throw InputError(what + ": non-finite vertex coordinates");
}

void check_surface(const MorphSurface& s, const std::string& what) {
  check_morph_input(s.F, s.pos_a, s.pos_b, what);
  const Eigen::Index nv = s.pos_a.rows();
  auto check = [&](const auto& m, const char* name, bool unit_range) {
    if (m.rows() == 0) return;
    if (m.rows() != nv)
      throw InputError(what + ": " + name + " has " + std::to_string(m.rows()) + " rows for " + std::to_string(nv) + " vertices");
    if (!m.allFinite() || (unit_range && (m.minCoeff() < 0 || m.maxCoeff() > 1)))
      throw InputError(what + ": " + name + (unit_range ? " must be finite and within 0..1" : " must be finite"));
  };
  check(s.nrm_a, "nrm_a", false), check(s.nrm_b, "nrm_b", false);
  check(s.colour_a, "colour_a", true), check(s.colour_b, "colour_b", true);
  check(s.uv_a, "uv_a", false), check(s.uv_b, "uv_b", false);
}

}  // namespace render_detail

Points vertex_normals(const Points& V, const Faces& F) {
  Points N = Points::Zero(V.rows(), 3);
  for (Eigen::Index k = 0; k < F.rows(); ++k) {
    const Eigen::RowVector3d x0 = V.row(F(k, 0)), x1 = V.row(F(k, 1)), x2 = V.row(F(k, 2));
    const Eigen::RowVector3d n = (x1 - x0).cross(x2 - x0);
    for (int j = 0; j < 3; ++j) N.row(F(k, j)) += n;
  }
  const Eigen::RowVector3d mean = V.rows() > 0 ? Eigen::RowVector3d(V.colwise().mean()) : Eigen::RowVector3d::Zero();
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    double len = N.row(i).norm();
    if (!(len > 0) || !std::isfinite(len)) {
      N.row(i) = V.row(i) - mean;
      len = N.row(i).norm();
      if (!(len > 0) || !std::isfinite(len)) {
        N.row(i) = Eigen::RowVector3d(0, 0, 1);
        len = 1;
      }
    }
    N.row(i) /= len;
  }
  return N;
}

namespace {

using Clock = std::chrono::steady_clock;

// GL 2.0+ entry points, fetched from the OSMesa context rather than linked, so they cannot resolve
// to another libGL loaded into the same process.
#define SM_GL_FUNCTIONS(X)                                           \
  X(PFNGLCREATESHADERPROC, CreateShader)                             \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                             \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                           \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                               \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                     \
  X(PFNGLDELETESHADERPROC, DeleteShader)                             \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                           \
  X(PFNGLATTACHSHADERPROC, AttachShader)                             \
  X(PFNGLBINDATTRIBLOCATIONPROC, BindAttribLocation)                 \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                               \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                             \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                   \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                 \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                 \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                                   \
  X(PFNGLUNIFORM3FPROC, Uniform3f)                                   \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                     \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                 \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                 \
  X(PFNGLBUFFERDATAPROC, BufferData)                                 \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                       \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                       \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)               \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)       \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                       \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                       \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                     \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                     \
  X(PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC, RenderbufferStorageMultisample) \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)       \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)         \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)                       \
  X(PFNGLVERTEXATTRIB4FPROC, VertexAttrib4f)                         \
  X(PFNGLVERTEXATTRIB2FPROC, VertexAttrib2f)                         \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                                   \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                           \
  X(PFNGLGENERATEMIPMAPPROC, GenerateMipmap)

struct Gl {
#define SM_GL_DECLARE(type, name) type name = nullptr;
  SM_GL_FUNCTIONS(SM_GL_DECLARE)
#undef SM_GL_DECLARE

  void load() {
#define SM_GL_LOAD(type, name)                                                              \
  name = reinterpret_cast<type>(OSMesaGetProcAddress("gl" #name));                          \
  if (!name) throw std::runtime_error("render: OSMesa does not provide gl" #name " (needs OpenGL 3.3)");
    SM_GL_FUNCTIONS(SM_GL_LOAD)
#undef SM_GL_LOAD
  }
};

// Owns the context; destroying it frees every GL object made in it.
struct ContextGuard {
  OSMesaContext ctx = nullptr;
  ~ContextGuard() {
    if (ctx) {
      OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
      OSMesaDestroyContext(ctx);
    }
  }
};

// Core 3.3 first; Mesa builds that lack a core profile for OSMesa usually still give a 3.3
// compatibility context, which runs the same `#version 330 core` shaders.
OSMesaContext create_context(std::string* tried) {
  for (const int profile : {OSMESA_CORE_PROFILE, OSMESA_COMPAT_PROFILE}) {
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
                           OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, profile, OSMESA_CONTEXT_MAJOR_VERSION, 3,
                           OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
    if (OSMesaContext ctx = OSMesaCreateContextAttribs(attribs, nullptr)) return ctx;
    *tried += profile == OSMESA_CORE_PROFILE ? " core 3.3" : ", compatibility 3.3";
  }
  return nullptr;
}

std::string gl_string(GLenum name) {
  const GLubyte* s = glGetString(name);
  return s ? reinterpret_cast<const char*>(s) : "";
}

void check_gl(const char* where) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04x", e);
    throw std::runtime_error(std::string("render: OpenGL error ") + code + " " + where);
  }
}

GLuint compile_shader(const Gl& gl, GLenum type, const char* source, const char* file) {
  const GLuint s = gl.CreateShader(type);
  gl.ShaderSource(s, 1, &source, nullptr);
  gl.CompileShader(s);
  GLint ok = 0, len = 0;
  gl.GetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    gl.GetShaderiv(s, GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<size_t>(std::max(len, 1)), '\0');
    gl.GetShaderInfoLog(s, len, nullptr, log.data());
    throw std::runtime_error(std::string("render: GLSL compile of ") + file + " failed: " + log.c_str());
  }
  return s;
}

GLuint link_program(const Gl& gl) {
  const GLuint vs = compile_shader(gl, GL_VERTEX_SHADER, shaders::morph_vert, "render/shaders/morph.vert");
  const GLuint fs = compile_shader(gl, GL_FRAGMENT_SHADER, shaders::morph_frag, "render/shaders/morph.frag");
  const GLuint prog = gl.CreateProgram();
  gl.AttachShader(prog, vs);
  gl.AttachShader(prog, fs);
  // Fixed locations, bound before linking, so the buffers below need no lookup.
  gl.BindAttribLocation(prog, 0, "pos_a");
  gl.BindAttribLocation(prog, 1, "pos_b");
  gl.BindAttribLocation(prog, 2, "nrm_a");
  gl.BindAttribLocation(prog, 3, "nrm_b");
  gl.BindAttribLocation(prog, 4, "col_a");
  gl.BindAttribLocation(prog, 5, "col_b");
  gl.BindAttribLocation(prog, 6, "uv_a");
  gl.BindAttribLocation(prog, 7, "uv_b");
  gl.LinkProgram(prog);
  GLint ok = 0, len = 0;
  gl.GetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (!ok) {
    gl.GetProgramiv(prog, GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<size_t>(std::max(len, 1)), '\0');
    gl.GetProgramInfoLog(prog, len, nullptr, log.data());
    throw std::runtime_error(std::string("render: GLSL link of the morph program failed: ") + log.c_str());
  }
  gl.DeleteShader(vs);  // flagged only; they live as long as the program
  gl.DeleteShader(fs);
  return prog;
}

void check_options(const RenderOptions& o) {
  auto bad = [](const std::string& m) { throw InputError("render options: " + m); };
  if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
    bad("width and height must be 1..16384 (got " + std::to_string(o.width) + " x " + std::to_string(o.height) + ")");
  if (o.frames < 2 || o.frames > 10000) bad("frames must be 2..10000 (got " + std::to_string(o.frames) + ")");
  if (o.samples < -1 || o.samples > 64) bad("samples must be -1 (automatic) or 0..64 (got " + std::to_string(o.samples) + ")");
  if (!(o.field_of_view_deg > 1 && o.field_of_view_deg < 170)) bad("field_of_view_deg must be in (1, 170)");
  if (!(o.margin >= 1 && o.margin < 100)) bad("margin must be in [1, 100)");
  const Eigen::Vector3d w(o.view_direction[0], o.view_direction[1], o.view_direction[2]);
  const Eigen::Vector3d up(o.up[0], o.up[1], o.up[2]);
  if (!(w.norm() > 0) || !w.allFinite()) bad("view_direction must be a non-zero vector");
  if (!(w.normalized().cross(up).norm() > 1e-6) || !up.allFinite()) bad("up must be non-zero and not parallel to view_direction");
  const Eigen::Vector3f l(o.light_direction[0], o.light_direction[1], o.light_direction[2]);
  if (!(l.norm() > 0) || !l.allFinite()) bad("light_direction must be a non-zero vector");
}

struct Camera {
  Eigen::Matrix4f view, projection;
};

Camera frame_both(const Points& A, const Points& B, const RenderOptions& o) {
  const Eigen::RowVector3d lo = A.colwise().minCoeff().cwiseMin(B.colwise().minCoeff());
  const Eigen::RowVector3d hi = A.colwise().maxCoeff().cwiseMax(B.colwise().maxCoeff());
  const Eigen::Vector3d c = (0.5 * (lo + hi)).transpose();
  double r = std::sqrt(std::max((A.rowwise() - c.transpose()).rowwise().squaredNorm().maxCoeff(),
                                (B.rowwise() - c.transpose()).rowwise().squaredNorm().maxCoeff()));
  if (!(r > 0)) r = 1;  // a single point: any scale shows it
  const double R = o.margin * r;
  const double phi = o.field_of_view_deg * M_PI / 180;
  const double d = R / std::sin(phi / 2);
  const Eigen::Vector3d w = Eigen::Vector3d(o.view_direction[0], o.view_direction[1], o.view_direction[2]).normalized();
  const Eigen::Vector3d right = Eigen::Vector3d(o.up[0], o.up[1], o.up[2]).cross(w).normalized();
  const Eigen::Vector3d u = w.cross(right);
  const Eigen::Vector3d eye = c + d * w;
  Eigen::Matrix4d V = Eigen::Matrix4d::Identity();
  V.block<1, 3>(0, 0) = right.transpose();
  V.block<1, 3>(1, 0) = u.transpose();
  V.block<1, 3>(2, 0) = w.transpose();
  V.block<3, 1>(0, 3) = -V.block<3, 3>(0, 0) * eye;

  const double aspect = static_cast<double>(o.width) / o.height;
  const double tan_half_y = aspect >= 1 ? std::tan(phi / 2) : std::tan(phi / 2) / aspect;
  const double f = 1 / tan_half_y;
  const double znear = 0.99 * (d - R), zfar = 1.01 * (d + R);
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = f / aspect;
  P(1, 1) = f;
  P(2, 2) = (zfar + znear) / (znear - zfar);
  P(2, 3) = 2 * zfar * znear / (znear - zfar);
  P(3, 2) = -1;
  return {V.cast<float>(), P.cast<float>()};
}

// OSMesa's bottom-up RGBA image as RGB rows, top row first (PNG's order).
void flip_to_rgb(const std::vector<unsigned char>& rgba, int w, int h, std::vector<unsigned char>& rgb) {
  rgb.resize(static_cast<size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y) {
    const unsigned char* src = rgba.data() + static_cast<size_t>(h - 1 - y) * w * 4;
    unsigned char* dst = rgb.data() + static_cast<size_t>(y) * w * 3;
    for (int x = 0; x < w; ++x, src += 4, dst += 3) {
      dst[0] = src[0];
      dst[1] = src[1];
      dst[2] = src[2];
    }
  }
}

// Writes top-down rows (RGB, or RGBA when alpha) as an 8-bit PNG, through a temporary file renamed into place.
void write_png_rows(const std::string& path, const unsigned char* rows, int w, int h, bool alpha) {
  write_file_atomically(path, [&](std::FILE* f) {
    png_image img;
    std::memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    img.width = static_cast<png_uint_32>(w);
    img.height = static_cast<png_uint_32>(h);
    img.format = alpha ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB;
    img.flags = PNG_IMAGE_FLAG_FAST;  // frames are intermediate: speed over size
    const int ok = png_image_write_to_stdio(&img, f, 0, rows, 0, nullptr);
    const std::string message = img.message;
    png_image_free(&img);
    if (!ok && !message.empty()) throw IOError(path + ": PNG write failed: " + message);
    return ok != 0;
  });
}

void write_png_rgb(const std::string& path, const std::vector<unsigned char>& rgb, int w, int h) {
  write_png_rows(path, rgb.data(), w, h, false);
}

std::string frame_name(int k) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%04d.png", k);
  return name;
}

// Index of a frame_NNNN.png name, or -1.
int frame_index(const std::string& name) {
  if (name.size() < 11 || name.compare(0, 6, "frame_") != 0 || name.compare(name.size() - 4, 4, ".png") != 0) return -1;
  const std::string digits = name.substr(6, name.size() - 10);
  if (digits.empty() || digits.size() > 9 || !std::all_of(digits.begin(), digits.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
    return -1;
  return std::stoi(digits);
}

void prepare_frames_dir(const std::string& dir, int frames) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw IOError(dir + ": cannot create the frames directory" + (ec ? ": " + ec.message() : ""));
  try {
    std::vector<fs::path> stale;  // collected first: removing while iterating is unspecified
    for (const auto& entry : fs::directory_iterator(dir))
      if (frame_index(entry.path().filename().string()) >= frames) stale.push_back(entry.path());
    for (const auto& p : stale) fs::remove(p);
  } catch (const fs::filesystem_error& e) {
    throw IOError(dir + ": cannot clear stale frames: " + e.what());
  }
}

}  // namespace

void write_png(const std::string& path, const Image& image) {
  if (image.empty() || image.rgba.size() != static_cast<size_t>(image.width) * image.height * 4)
    throw IOError(path + ": no image to write");
  write_png_rows(path, image.rgba.data(), image.width, image.height, true);
}

RenderStats render_morph_frames(const Faces& F, const Points& pos_a, const Points& pos_b,
                                const std::string& frames_dir, const RenderOptions& options) {
  render_detail::check_morph_input(F, pos_a, pos_b, "render_morph_frames");
  MorphSurface surface;
  surface.F = F, surface.pos_a = pos_a, surface.pos_b = pos_b;
  return render_morph_frames(surface, frames_dir, options);
}

RenderStats render_morph_frames(const MorphSurface& surface, const std::string& frames_dir, const RenderOptions& options) {
  const Faces& F = surface.F;
  const Points &pos_a = surface.pos_a, &pos_b = surface.pos_b;
  render_detail::check_surface(surface, "render_morph_frames");
  check_options(options);
  const int w = options.width, h = options.height;
  const auto t_setup = Clock::now();
  prepare_frames_dir(frames_dir, options.frames);

  // The buffer OSMesa renders into; declared before the guard so it outlives the context.
  std::vector<unsigned char> pixels(static_cast<size_t>(w) * h * 4);
  ContextGuard guard;
  std::string tried;
  guard.ctx = create_context(&tried);
  if (!guard.ctx)
    throw std::runtime_error("render: OSMesaCreateContextAttribs failed for an OpenGL" + tried +
                             " context (is Mesa's libOSMesa with llvmpipe installed?)");
  if (!OSMesaMakeCurrent(guard.ctx, pixels.data(), GL_UNSIGNED_BYTE, w, h))
    throw std::runtime_error("render: OSMesaMakeCurrent failed for a " + std::to_string(w) + " x " + std::to_string(h) + " buffer");
  GLint max_w = 0, max_h = 0;
  OSMesaGetIntegerv(OSMESA_MAX_WIDTH, &max_w);
  OSMesaGetIntegerv(OSMESA_MAX_HEIGHT, &max_h);
  if ((max_w > 0 && w > max_w) || (max_h > 0 && h > max_h))
    throw InputError("render options: " + std::to_string(w) + " x " + std::to_string(h) + " exceeds OSMesa's maximum " +
                     std::to_string(max_w) + " x " + std::to_string(max_h));

  RenderStats stats;
  stats.gl_renderer = gl_string(GL_RENDERER);
  stats.gl_version = gl_string(GL_VERSION);
  Gl gl;
  gl.load();
  const GLuint prog = link_program(gl);
  gl.UseProgram(prog);

  // Vertex data: float streams on attribute locations 0..7 (positions and normals vec3, colours
  // vec4, texture coordinates vec2), and the faces as uint32. A look a side lacks is a constant:
  // its colour RenderOptions::colour (white under its texture), its coordinates (0, 0).
  using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const FloatRows streams[8] = {
      pos_a.cast<float>(),
      pos_b.cast<float>(),
      (surface.nrm_a.rows() ? surface.nrm_a : vertex_normals(pos_a, F)).cast<float>(),
      (surface.nrm_b.rows() ? surface.nrm_b : vertex_normals(pos_b, F)).cast<float>(),
      surface.colour_a.cast<float>(),
      surface.colour_b.cast<float>(),
      surface.uv_a.cast<float>(),
      surface.uv_b.cast<float>()};
  const bool textured[2] = {surface.uv_a.rows() > 0 && surface.texture_a && !surface.texture_a->empty(),
                            surface.uv_b.rows() > 0 && surface.texture_b && !surface.texture_b->empty()};
  GLuint vao = 0, vbo[9] = {};
  gl.GenVertexArrays(1, &vao);
  gl.BindVertexArray(vao);
  gl.GenBuffers(9, vbo);
  for (GLuint loc = 0; loc < 8; ++loc) {
    if (streams[loc].rows() == 0) {
      const bool side_b = loc % 2 == 1;
      if (loc < 6) {
        if (textured[side_b])
          gl.VertexAttrib4f(loc, 1.0f, 1.0f, 1.0f, 1.0f);
        else
          gl.VertexAttrib4f(loc, options.colour[0], options.colour[1], options.colour[2], 1.0f);
      } else {
        gl.VertexAttrib2f(loc, 0.0f, 0.0f);
      }
      continue;
    }
    gl.BindBuffer(GL_ARRAY_BUFFER, vbo[loc]);
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(streams[loc].size() * sizeof(float)), streams[loc].data(), GL_STATIC_DRAW);
    gl.VertexAttribPointer(loc, static_cast<GLint>(streams[loc].cols()), GL_FLOAT, GL_FALSE, 0, nullptr);
    gl.EnableVertexAttribArray(loc);
  }
  // Textures on units 0 (A) and 1 (B).
  GLuint tex[2] = {};
  glGenTextures(2, tex);
  // Bilinear from the nearest mip level (trilinear cost ~15% more per frame on llvmpipe in
  // bench_render --textured, measured at load 7), repeating outside [0, 1] as OBJ's default.
  for (int side = 0; side < 2; ++side) {
    const std::shared_ptr<const Image>& img = side ? surface.texture_b : surface.texture_a;
    if (!textured[side]) continue;
    gl.ActiveTexture(GL_TEXTURE0 + side);
    glBindTexture(GL_TEXTURE_2D, tex[side]);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, img->width, img->height, 0, GL_RGBA, GL_UNSIGNED_BYTE, img->rgba.data());
    gl.GenerateMipmap(GL_TEXTURE_2D);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    check_gl("while uploading a texture");
  }
  gl.Uniform1i(gl.GetUniformLocation(prog, "image_a"), 0);
  gl.Uniform1i(gl.GetUniformLocation(prog, "image_b"), 1);
  gl.Uniform1i(gl.GetUniformLocation(prog, "textured_a"), textured[0] ? 1 : 0);
  gl.Uniform1i(gl.GetUniformLocation(prog, "textured_b"), textured[1] ? 1 : 0);
  static_assert(sizeof(int) == sizeof(GLuint), "faces are uploaded as they are");
  gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, vbo[8]);
  gl.BufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(F.size() * sizeof(int)), F.data(), GL_STATIC_DRAW);

  const Camera cam = frame_both(pos_a, pos_b, options);
  gl.UniformMatrix4fv(gl.GetUniformLocation(prog, "view"), 1, GL_FALSE, cam.view.data());  // Eigen: column-major, as GL
  gl.UniformMatrix4fv(gl.GetUniformLocation(prog, "projection"), 1, GL_FALSE, cam.projection.data());
  const Eigen::Vector3f light =
      Eigen::Vector3f(options.light_direction[0], options.light_direction[1], options.light_direction[2]).normalized();
  gl.Uniform3f(gl.GetUniformLocation(prog, "light_dir"), light.x(), light.y(), light.z());
  gl.Uniform1f(gl.GetUniformLocation(prog, "ambient"), options.ambient);
  gl.Uniform1f(gl.GetUniformLocation(prog, "diffuse"), options.diffuse);
  gl.Uniform1f(gl.GetUniformLocation(prog, "specular"), options.specular);
  gl.Uniform1f(gl.GetUniformLocation(prog, "shininess"), options.shininess);
  const GLint t_loc = gl.GetUniformLocation(prog, "t");

  // Anti-aliasing: draw into a multisampled framebuffer and resolve it into OSMesa's (ours).
  GLint max_samples = 0;
  glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
  const int wanted = options.samples >= 0 ? options.samples : (static_cast<long>(w) * h <= 512L * 512 ? 4 : 0);
  stats.samples = wanted > 1 ? std::min(wanted, static_cast<int>(max_samples)) : 0;
  if (stats.samples < 2) stats.samples = 0;
  GLuint fbo = 0, rb[2] = {};
  if (stats.samples) {
    gl.GenFramebuffers(1, &fbo);
    gl.BindFramebuffer(GL_FRAMEBUFFER, fbo);
    gl.GenRenderbuffers(2, rb);
    gl.BindRenderbuffer(GL_RENDERBUFFER, rb[0]);
    gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, stats.samples, GL_RGBA8, w, h);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[0]);
    gl.BindRenderbuffer(GL_RENDERBUFFER, rb[1]);
    gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, stats.samples, GL_DEPTH_COMPONENT24, w, h);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb[1]);
    const GLenum status = gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("render: multisampled framebuffer (" + std::to_string(stats.samples) +
                               " samples) incomplete, status " + std::to_string(status) + "; use samples = 0");
  }
  glViewport(0, 0, w, h);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);  // two-sided lighting: back faces are drawn and lit
  glClearColor(options.background[0], options.background[1], options.background[2], 1.0f);
  check_gl("while setting up the morph program");
  stats.time_setup_s = seconds_since(t_setup);

  // Frame k's PNG is encoded on a worker thread while frame k + 1 is drawn (one encode in flight,
  // two RGB buffers), so the slower of the two steps sets the frame rate rather than their sum.
  const auto t_loop = Clock::now();
  std::vector<unsigned char> rgb[2];
  std::future<double> encoding;
  const std::filesystem::path dir(frames_dir);
  for (int k = 0; k < options.frames; ++k) {
    const auto t0 = Clock::now();
    const float t = static_cast<float>(k) / static_cast<float>(options.frames - 1);
    if (fbo) gl.BindFramebuffer(GL_FRAMEBUFFER, fbo);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    gl.Uniform1f(t_loc, t);
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(F.size()), GL_UNSIGNED_INT, nullptr);
    if (fbo) {
      gl.BindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
      gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
      gl.BlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
    glFinish();  // OSMesa copies the finished image into `pixels` here
    check_gl("while drawing a frame");
    stats.time_draw_s += seconds_since(t0);
    std::vector<unsigned char>& out = rgb[k % 2];  // the encode in flight reads the other one
    flip_to_rgb(pixels, w, h, out);
    if (encoding.valid()) stats.time_png_s += encoding.get();  // rethrows its IOError
    const std::string path = (dir / frame_name(k)).string();
    encoding = std::async(std::launch::async, [path, &out, w, h] {
      const auto te = Clock::now();
      write_png_rgb(path, out, w, h);
      return seconds_since(te);
    });
    ++stats.frames;
  }
  if (encoding.valid()) stats.time_png_s += encoding.get();
  stats.time_s = seconds_since(t_loop);
  stats.fps = stats.time_s > 0 ? stats.frames / stats.time_s : 0;
  return stats;
}

}  // namespace sm
