// Morph renderer and glTF export: frames rendered through OSMesa are read back with libpng and
// checked pixel by pixel; the .glb is loaded back with tinygltf and compared with the input.
// No skip when OSMesa cannot make a context: CI has it, so that is a failure.
#include <gtest/gtest.h>
#include <png.h>
#include <tiny_gltf.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "errors.hpp"
#include "png_image.hpp"
#include "render.hpp"
#include "shapes.hpp"

namespace {

namespace fs = std::filesystem;
using sm::Faces;
using sm::Points;

using sm::testing::Image;
using sm::testing::read_png;

/// A fresh directory per test, removed afterwards.
class RenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("sm_test_render_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

sm::RenderOptions small_options() {
  sm::RenderOptions o;
  o.width = 64;
  o.height = 64;
  o.frames = 3;
  o.background = {0.2f, 0.4f, 0.6f};
  return o;
}

constexpr std::array<int, 3> kBackground = {51, 102, 153};  // small_options().background in 8 bits

bool is_background(const std::array<int, 3>& c) {
  for (int j = 0; j < 3; ++j)
    if (std::abs(c[j] - kBackground[j]) > 1) return false;
  return true;
}

int count_foreground(const Image& im, int y0, int y1) {
  int n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < im.width; ++x) n += !is_background(im.at(x, y));
  return n;
}

TEST(VertexNormals, IcosphereNormalsAreRadial) {
  const sm::TriMesh m = sm::shapes::icosphere(2);
  const Points N = sm::vertex_normals(m.V, m.F);
  ASSERT_EQ(N.rows(), m.V.rows());
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    EXPECT_NEAR(N.row(i).norm(), 1.0, 1e-12);
    EXPECT_GT(N.row(i).dot(m.V.row(i)), 0.995) << "vertex " << i;
  }
}

TEST(VertexNormals, DegenerateFacesGiveFiniteUnitNormals) {
  Points V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 0, 0;  // collinear: zero area
  Faces F(1, 3);
  F << 0, 1, 2;
  const Points N = sm::vertex_normals(V, F);
  ASSERT_TRUE(N.allFinite());
  for (Eigen::Index i = 0; i < 3; ++i) EXPECT_NEAR(N.row(i).norm(), 1.0, 1e-12);
}

TEST_F(RenderTest, FramesOfIcosphereToBumpySphere) {
  const sm::TriMesh a = sm::shapes::icosphere(3);
  const sm::TriMesh b = sm::shapes::bumpy_sphere(3, 0.35, 7);  // same faces and vertex order
  ASSERT_EQ(a.F, b.F);
  const fs::path frames = dir_ / "frames";
  const sm::RenderStats st = sm::render_morph_frames(a.F, a.V, b.V, frames.string(), small_options());
  EXPECT_EQ(st.frames, 3);
  EXPECT_GT(st.fps, 0);
  EXPECT_FALSE(st.gl_renderer.empty());
  EXPECT_FALSE(st.gl_version.empty());

  std::vector<Image> im;
  for (int k = 0; k < 3; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d.png", k);
    ASSERT_TRUE(fs::exists(frames / name)) << name;
    im.push_back(read_png(frames / name));
    ASSERT_EQ(im[k].width, 64);
    ASSERT_EQ(im[k].height, 64);
    EXPECT_FALSE(is_background(im[k].at(32, 32))) << "frame " << k << ": centre shows the background";
    for (auto [x, y] : {std::pair{0, 0}, {63, 0}, {0, 63}, {63, 63}})
      EXPECT_TRUE(is_background(im[k].at(x, y))) << "frame " << k << " corner " << x << "," << y;
  }
  EXPECT_NE(im[0].rgb, im[2].rgb) << "t = 0 and t = 1 render the same image";
  EXPECT_NE(im[0].rgb, im[1].rgb);
  // No temporary files left behind, and nothing else written.
  EXPECT_EQ(std::distance(fs::directory_iterator(frames), fs::directory_iterator{}), 3);
}

TEST_F(RenderTest, ScaledCopyGrowsAndUpIsUp) {
  const sm::TriMesh a = sm::shapes::icosphere(3);
  // B = A scaled by 1.6: the silhouette grows from frame 0 to frame 2.
  const Points scaled = 1.6 * a.V;
  sm::render_morph_frames(a.F, a.V, scaled, (dir_ / "s").string(), small_options());
  const Image s0 = read_png(dir_ / "s" / "frame_0000.png"), s2 = read_png(dir_ / "s" / "frame_0002.png");
  EXPECT_GT(count_foreground(s2, 0, 64), count_foreground(s0, 0, 64) * 2);

  // B = A moved up (+y, the default up): at t = 0 the sphere sits in the lower half of the
  // picture, at t = 1 in the upper half; PNG rows are top first, so this checks the flip.
  Points lifted = a.V;
  lifted.col(1).array() += 2.0;
  sm::RenderOptions o = small_options();
  o.view_direction = {0, 0, 1};
  sm::render_morph_frames(a.F, a.V, lifted, (dir_ / "u").string(), o);
  const Image u0 = read_png(dir_ / "u" / "frame_0000.png"), u2 = read_png(dir_ / "u" / "frame_0002.png");
  EXPECT_GT(count_foreground(u0, 32, 64), 4 * count_foreground(u0, 0, 32)) << "t = 0 should be low in the image";
  EXPECT_GT(count_foreground(u2, 0, 32), 4 * count_foreground(u2, 32, 64)) << "t = 1 should be high in the image";
}

TEST_F(RenderTest, IdenticalShapesGiveIdenticalFramesAndRuns) {
  const sm::TriMesh a = sm::shapes::bumpy_sphere(2, 0.3, 3);
  sm::render_morph_frames(a.F, a.V, a.V, (dir_ / "one").string(), small_options());
  sm::render_morph_frames(a.F, a.V, a.V, (dir_ / "two").string(), small_options());
  const Image f0 = read_png(dir_ / "one" / "frame_0000.png");
  ASSERT_EQ(f0.width, 64);
  EXPECT_EQ(f0.rgb, read_png(dir_ / "one" / "frame_0001.png").rgb);
  EXPECT_EQ(f0.rgb, read_png(dir_ / "one" / "frame_0002.png").rgb);
  EXPECT_EQ(f0.rgb, read_png(dir_ / "two" / "frame_0000.png").rgb) << "two runs differ";
}

TEST_F(RenderTest, MultisamplingSmoothsEdgesOnly) {
  const sm::TriMesh a = sm::shapes::icosphere(3);
  sm::RenderOptions o = small_options();
  o.frames = 2;
  o.samples = 0;
  const sm::RenderStats s0 = sm::render_morph_frames(a.F, a.V, a.V, (dir_ / "s0").string(), o);
  o.samples = 4;
  const sm::RenderStats s4 = sm::render_morph_frames(a.F, a.V, a.V, (dir_ / "s4").string(), o);
  o.samples = -1;  // automatic: 4 at this size
  const sm::RenderStats sa = sm::render_morph_frames(a.F, a.V, a.V, (dir_ / "sa").string(), o);
  EXPECT_EQ(s0.samples, 0);
  EXPECT_EQ(s4.samples, 4);
  EXPECT_EQ(sa.samples, 4);
  const Image i0 = read_png(dir_ / "s0" / "frame_0000.png"), i4 = read_png(dir_ / "s4" / "frame_0000.png");
  EXPECT_NE(i0.rgb, i4.rgb) << "4x MSAA changed nothing";
  EXPECT_EQ(i4.rgb, read_png(dir_ / "sa" / "frame_0000.png").rgb);
  // Inside the silhouette the shading is the same (within rounding of the resolve).
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(i0.at(32, 32)[j], i4.at(32, 32)[j], 2);
}

TEST_F(RenderTest, StaleFramesAreRemovedOthersKept) {
  const sm::TriMesh a = sm::shapes::icosphere(1);
  const fs::path frames = dir_ / "frames";
  fs::create_directories(frames);
  std::ofstream(frames / "frame_0009.png") << "stale";
  std::ofstream(frames / "notes.txt") << "mine";
  sm::render_morph_frames(a.F, a.V, a.V, frames.string(), small_options());
  EXPECT_FALSE(fs::exists(frames / "frame_0009.png"));
  EXPECT_TRUE(fs::exists(frames / "notes.txt"));
  EXPECT_TRUE(fs::exists(frames / "frame_0002.png"));
}

TEST_F(RenderTest, BadInputsAndPaths) {
  const sm::TriMesh a = sm::shapes::icosphere(1);
  const Points fewer = a.V.topRows(a.V.rows() - 1);
  EXPECT_THROW(sm::render_morph_frames(a.F, a.V, fewer, (dir_ / "f").string(), small_options()), sm::InputError);
  EXPECT_THROW(sm::write_morph_glb((dir_ / "x.glb").string(), a.F, a.V, fewer), sm::InputError);
  sm::RenderOptions one = small_options();
  one.frames = 1;
  EXPECT_THROW(sm::render_morph_frames(a.F, a.V, a.V, (dir_ / "f").string(), one), sm::InputError);
  Points nan = a.V;
  nan(0, 0) = std::nan("");
  EXPECT_THROW(sm::write_morph_glb((dir_ / "x.glb").string(), a.F, a.V, nan), sm::InputError);

  EXPECT_THROW(sm::write_morph_glb((dir_ / "missing" / "x.glb").string(), a.F, a.V, a.V), sm::IOError);
  std::ofstream(dir_ / "plain_file") << "x";
  EXPECT_THROW(sm::render_morph_frames(a.F, a.V, a.V, (dir_ / "plain_file" / "frames").string(), small_options()),
               sm::IOError);
  try {
    sm::write_morph_glb("/nonexistent_sm_dir/morph.glb", a.F, a.V, a.V);
    ADD_FAILURE() << "no IOError";
  } catch (const sm::IOError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_sm_dir/morph.glb"), std::string::npos) << e.what();
  }
}

// Bytes of accessor `i` as floats (tightly packed float vec3 / scalar).
std::vector<float> floats(const tinygltf::Model& m, int i) {
  const tinygltf::Accessor& acc = m.accessors.at(i);
  EXPECT_EQ(acc.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const tinygltf::BufferView& bv = m.bufferViews.at(acc.bufferView);
  const int comps = tinygltf::GetNumComponentsInType(acc.type);
  EXPECT_TRUE(acc.ByteStride(bv) == comps * 4);
  std::vector<float> out(acc.count * comps);
  std::memcpy(out.data(), m.buffers.at(bv.buffer).data.data() + bv.byteOffset + acc.byteOffset, out.size() * 4);
  return out;
}

void expect_bounds(const tinygltf::Accessor& acc, const std::vector<float>& v) {
  ASSERT_EQ(acc.minValues.size(), 3u);
  ASSERT_EQ(acc.maxValues.size(), 3u);
  for (int j = 0; j < 3; ++j) {
    float lo = v[j], hi = v[j];
    for (size_t i = j; i < v.size(); i += 3) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
    EXPECT_EQ(acc.minValues[j], lo);
    EXPECT_EQ(acc.maxValues[j], hi);
  }
}

TEST_F(RenderTest, GlbRoundTrip) {
  const sm::TriMesh a = sm::shapes::icosphere(2);
  const sm::TriMesh b = sm::shapes::bumpy_sphere(2, 0.3, 11);
  const std::string path = (dir_ / "morph.glb").string();
  sm::write_morph_glb(path, a.F, a.V, b.V);

  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, path)) << err;
  EXPECT_TRUE(err.empty()) << err;
  ASSERT_EQ(m.meshes.size(), 1u);
  ASSERT_EQ(m.meshes[0].primitives.size(), 1u);
  const tinygltf::Primitive& p = m.meshes[0].primitives[0];
  EXPECT_EQ(p.mode, TINYGLTF_MODE_TRIANGLES);
  EXPECT_EQ(m.meshes[0].weights, std::vector<double>{0.0});

  // Indices: 3|F| uint32, equal to F.
  const tinygltf::Accessor& ia = m.accessors.at(p.indices);
  ASSERT_EQ(ia.count, static_cast<size_t>(3 * a.F.rows()));
  ASSERT_EQ(ia.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
  const tinygltf::BufferView& ibv = m.bufferViews.at(ia.bufferView);
  std::vector<uint32_t> idx(ia.count);
  std::memcpy(idx.data(), m.buffers[0].data.data() + ibv.byteOffset + ia.byteOffset, idx.size() * 4);
  for (Eigen::Index k = 0; k < a.F.rows(); ++k)
    for (int j = 0; j < 3; ++j) ASSERT_EQ(idx[3 * k + j], static_cast<uint32_t>(a.F(k, j)));

  // Base: POSITION = A (as float), NORMAL unit; target: POSITION = B - A, NORMAL present.
  ASSERT_TRUE(p.attributes.count("POSITION"));
  ASSERT_TRUE(p.attributes.count("NORMAL"));
  const std::vector<float> pos = floats(m, p.attributes.at("POSITION"));
  ASSERT_EQ(pos.size(), static_cast<size_t>(a.V.size()));
  for (Eigen::Index i = 0; i < a.V.rows(); ++i)
    for (int j = 0; j < 3; ++j) ASSERT_EQ(pos[3 * i + j], static_cast<float>(a.V(i, j)));
  expect_bounds(m.accessors[p.attributes.at("POSITION")], pos);
  const std::vector<float> nrm = floats(m, p.attributes.at("NORMAL"));
  ASSERT_EQ(nrm.size(), pos.size());
  for (size_t i = 0; i < nrm.size(); i += 3)
    EXPECT_NEAR(std::sqrt(nrm[i] * nrm[i] + nrm[i + 1] * nrm[i + 1] + nrm[i + 2] * nrm[i + 2]), 1.0, 1e-6);

  ASSERT_EQ(p.targets.size(), 1u);
  ASSERT_TRUE(p.targets[0].count("POSITION"));
  ASSERT_TRUE(p.targets[0].count("NORMAL"));
  const std::vector<float> d = floats(m, p.targets[0].at("POSITION"));
  ASSERT_EQ(d.size(), pos.size());
  for (Eigen::Index i = 0; i < a.V.rows(); ++i)
    for (int j = 0; j < 3; ++j) ASSERT_EQ(d[3 * i + j], static_cast<float>(b.V(i, j) - a.V(i, j)));
  expect_bounds(m.accessors[p.targets[0].at("POSITION")], d);
  const std::vector<float> dn = floats(m, p.targets[0].at("NORMAL"));
  const Points nb = sm::vertex_normals(b.V, b.F);
  for (Eigen::Index i = 0; i < a.V.rows(); ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(nrm[3 * i + j] + dn[3 * i + j], nb(i, j), 1e-6);

  // The weight animation that viewers play.
  ASSERT_EQ(m.animations.size(), 1u);
  ASSERT_EQ(m.animations[0].channels.size(), 1u);
  EXPECT_EQ(m.animations[0].channels[0].target_path, "weights");
  EXPECT_EQ(m.animations[0].channels[0].target_node, 0);
  EXPECT_EQ(m.nodes.at(0).mesh, 0);
}

TEST_F(RenderTest, GifFromFrames) {
  const sm::TriMesh a = sm::shapes::icosphere(2);
  const sm::TriMesh b = sm::shapes::bumpy_sphere(2, 0.3, 5);
  const fs::path frames = dir_ / "frames";
  sm::render_morph_frames(a.F, a.V, b.V, frames.string(), small_options());
  const fs::path gif = dir_ / "morph.gif";
  sm::make_gif(frames.string(), gif.string(), 5);
  std::ifstream in(gif, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GE(bytes.size(), 6u);
  EXPECT_EQ(bytes.substr(0, 4), "GIF8");
  EXPECT_NE(bytes.find("NETSCAPE2.0"), std::string::npos) << "no looping extension (-loop 0)";
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "left behind: " << e.path();

  EXPECT_THROW(sm::make_gif((dir_ / "nothing").string(), gif.string()), sm::InputError);
  EXPECT_THROW(sm::make_gif(frames.string(), (dir_ / "missing" / "m.gif").string()), sm::IOError);
}

TEST_F(RenderTest, GifWithoutImageMagickSaysSo) {
  const sm::TriMesh a = sm::shapes::icosphere(1);
  const fs::path frames = dir_ / "frames";
  sm::render_morph_frames(a.F, a.V, a.V, frames.string(), small_options());
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  const fs::path empty = dir_ / "empty_bin";
  fs::create_directories(empty);
  setenv("PATH", empty.c_str(), 1);
  std::string message;
  try {
    sm::make_gif(frames.string(), (dir_ / "m.gif").string());
  } catch (const sm::IOError& e) {
    message = e.what();
  }
  setenv("PATH", saved.c_str(), 1);
  EXPECT_NE(message.find("imagemagick"), std::string::npos) << "message: " << message;
  EXPECT_FALSE(fs::exists(dir_ / "m.gif"));
}

}  // namespace
