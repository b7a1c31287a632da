// Colours and textures through the morph (issue 18): the readers (OBJ v r g b / vt / mtllib +
// map_Kd, COFF / STOFF, PLY colours, per-vertex and per-corner coordinates, TextureFile), their
// refusals (a named material library or image that is missing or unreadable), the writers' round
// trip, the reorientation of per-corner rows, the carrying onto the merged mesh (an attribute linear
// in position on A is reproduced at every merged vertex, across a seam too), the split at seams,
// the frames (t = 0 and t = 1 match renders of A and of B with their own looks) and morph.glb's
// COLOR_0 with its morph target.
#include <gtest/gtest.h>
#include <unistd.h>
#include <Eigen/Geometry>
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "attributes.hpp"
#include "errors.hpp"
#include "mesh_io.hpp"
#include "overlay.hpp"
#include "png_image.hpp"
#include "render.hpp"
#include "shapes.hpp"
#include "topology.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sm;

class Attributes : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("sm_test_attributes_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!std::getenv("SM_KEEP")) fs::remove_all(dir_);
  }
  std::string p(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) const { std::ofstream(p(name)) << text; }
  fs::path dir_;
};

// An 8 x 8 checker of two colours (cells of `cell` pixels), top row first.
Image checker(int size, int cell, std::array<std::uint8_t, 3> c0, std::array<std::uint8_t, 3> c1) {
  Image img;
  img.width = img.height = size;
  img.rgba.resize(static_cast<size_t>(size) * size * 4);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const auto& c = ((x / cell + y / cell) % 2) ? c1 : c0;
      std::uint8_t* px = img.rgba.data() + (static_cast<size_t>(y) * size + x) * 4;
      px[0] = c[0], px[1] = c[1], px[2] = c[2], px[3] = 255;
    }
  return img;
}

// A unit-sphere mesh's vertex as texture coordinates: longitude / latitude, with a seam where
// longitude wraps (faces straddling it take u + 1 on their west side), so the map is continuous
// inside every face.
void spherical_uv(const TriMesh& m, SurfaceAttributes& a) {
  const Eigen::Index nf = m.F.rows();
  TexCoords corner(3 * nf, 2);
  for (Eigen::Index f = 0; f < nf; ++f) {
    double u[3], v[3];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d x = m.V.row(m.F(f, k)).normalized();
      u[k] = (std::atan2(x.y(), x.x()) + M_PI) / (2 * M_PI);
      v[k] = std::acos(std::clamp(x.z(), -1.0, 1.0)) / M_PI;
    }
    const double hi = std::max({u[0], u[1], u[2]});
    for (int k = 0; k < 3; ++k) {
      if (hi - u[k] > 0.5) u[k] += 1;  // across the seam
      corner.row(3 * f + k) << u[k], v[k];
    }
  }
  index_corner_uv(corner, a.uv, a.uv_faces);
}

TEST_F(Attributes, ObjWithColoursCoordinatesAndMaterialIsReadAndRoundTrips) {
  write_png(p("tex.png"), checker(16, 4, {255, 0, 0}, {0, 0, 255}));
  write("m.mtl", "newmtl skin\nKd 1 1 1\nmap_Kd -s 1 1 1 tex.png\n");
  write("m.obj",
        "mtllib m.mtl\n"
        "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 0 0 1 0.5 0.5 0.5\n"
        "vt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt 0.5 0.5\n"
        "usemtl skin\nf 1/1 3/3 2/2\nf 1/1 2/2 4/4\nf 1/5 4/4 3/3\nf 2/2 3/3 4/4\n");
  ReadInfo info;
  SurfaceAttributes a;
  const TriMesh m = read_mesh(p("m.obj"), &info, &a);
  ASSERT_TRUE(a.has_colour());
  EXPECT_DOUBLE_EQ(a.colour(1, 1), 1.0);
  EXPECT_DOUBLE_EQ(a.colour(3, 0), 0.5);
  EXPECT_DOUBLE_EQ(a.colour(3, 3), 1.0);  // no alpha given: opaque
  ASSERT_TRUE(a.has_uv());
  EXPECT_EQ(a.uv.rows(), 5);
  EXPECT_EQ(a.uv_faces(2, 0), 4);  // vertex 1 has coordinates 1 and 5: a seam
  ASSERT_TRUE(a.has_texture());
  EXPECT_EQ(a.texture->width, 16);
  EXPECT_EQ(a.material, "skin");
  EXPECT_TRUE(info.attribute_notes.empty());

  for (const char* ext : {".obj", ".ply"}) {
    const std::string out = p(std::string("out") + ext);
    write_mesh(out, m, &a, "tex.png");
    SurfaceAttributes b;
    const TriMesh r = read_mesh(out, nullptr, &b);
    EXPECT_EQ(r.F, m.F) << ext;
    ASSERT_TRUE(b.has_uv() && b.has_colour() && b.has_texture()) << ext;
    for (Eigen::Index f = 0; f < m.F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        EXPECT_EQ(b.uv.row(b.uv_faces(f, k)), a.uv.row(a.uv_faces(f, k))) << ext;
    const double tol = std::string(ext) == ".ply" ? 0.5 / 255 + 1e-12 : 0.0;  // PLY colours are bytes
    EXPECT_LE((b.colour - a.colour).cwiseAbs().maxCoeff(), tol) << ext;
  }
  EXPECT_TRUE(fs::exists(p("out.mtl")));
}

TEST_F(Attributes, MissingOrBrokenMaterialsAndImagesAreRefusedByName) {
  const std::string body = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
                           "usemtl m\nf 1/1 3/3 2/2\nf 1/1 2/2 4/4\nf 1/1 4/4 3/3\nf 2/2 3/3 4/4\n";
  write("no_mtl.obj", "mtllib absent.mtl\n" + body);
  write("no_img.mtl", "newmtl m\nmap_Kd missing.png\n");
  write("no_img.obj", "mtllib no_img.mtl\n" + body);
  write("junk.png", "this is not an image");
  write("bad_img.mtl", "newmtl m\nmap_Kd junk.png\n");
  write("bad_img.obj", "mtllib bad_img.mtl\n" + body);
  write("bad_vt.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n");
  auto message = [&](const std::string& file, bool with_attributes) {
    SurfaceAttributes a;
    try {
      read_mesh(p(file), nullptr, with_attributes ? &a : nullptr);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  for (bool with : {true, false}) {  // refused alike when only the geometry is asked for
    EXPECT_NE(message("no_mtl.obj", with).find("absent.mtl"), std::string::npos) << message("no_mtl.obj", with);
    const std::string m = message("no_img.obj", with);
    EXPECT_NE(m.find("missing.png"), std::string::npos) << m;
    EXPECT_NE(m.find("no such file"), std::string::npos) << m;
    EXPECT_NE(m.find("no_img.mtl:2"), std::string::npos) << m;  // where it was named
    const std::string b = message("bad_img.obj", with);
    EXPECT_NE(b.find("junk.png"), std::string::npos) << b;
    EXPECT_NE(b.find("cannot be decoded"), std::string::npos) << b;
  }
  const std::string vt = message("bad_vt.obj", true);
  EXPECT_NE(vt.find("line 5"), std::string::npos) << vt;
  EXPECT_NE(vt.find("texture coordinate 2"), std::string::npos) << vt;
}

TEST_F(Attributes, PartialAttributesAreDroppedWithANote) {
  write("part.obj", "v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\n"
                    "f 1/1 3/1 2/1\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  ReadInfo info;
  SurfaceAttributes a;
  read_mesh(p("part.obj"), &info, &a);
  EXPECT_TRUE(a.empty());
  ASSERT_EQ(info.attribute_notes.size(), 2u);
  EXPECT_NE(info.attribute_notes[0].find("1 of 4 vertices"), std::string::npos) << info.attribute_notes[0];
  EXPECT_NE(info.attribute_notes[1].find("1 of 4 faces"), std::string::npos) << info.attribute_notes[1];
}

TEST_F(Attributes, OffAndPlyColoursAndCoordinates) {
  // COFF with integer colours (0..255) and with real ones (0..1); STCOFF with both.
  const std::string faces = "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  write("int.off", "COFF\n4 4 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0\n0 1 0 0 0 255\n0 0 1 51 51 51\n" + faces);
  write("real.off", "COFF\n4 4 0\n0 0 0 1.0 0 0\n1 0 0 0 1 0\n0 1 0 0 0 1\n0 0 1 0.2 0.2 0.2\n" + faces);
  write("st.off", "STCOFF\n4 4 0\n0 0 0 1.0 0 0 0.1 0.2\n1 0 0 0 1 0 0.3 0.4\n0 1 0 0 0 1 0.5 0.6\n0 0 1 0.2 0.2 0.2 0.7 0.8\n" + faces);
  for (const char* f : {"int.off", "real.off", "st.off"}) {
    SurfaceAttributes a;
    read_mesh(p(f), nullptr, &a);
    ASSERT_TRUE(a.has_colour()) << f;
    EXPECT_NEAR(a.colour(0, 0), 1.0, 1e-15) << f;
    EXPECT_NEAR(a.colour(1, 1), 1.0, 1e-15) << f;
    EXPECT_NEAR(a.colour(3, 2), 0.2, 1e-15) << f;
    EXPECT_NEAR(a.colour(1, 3), 1.0, 1e-15) << f;
  }
  SurfaceAttributes st;
  const TriMesh m = read_mesh(p("st.off"), nullptr, &st);
  ASSERT_TRUE(st.has_uv());
  EXPECT_EQ(st.uv_faces, m.F);  // per vertex
  EXPECT_DOUBLE_EQ(st.uv(2, 1), 0.6);
  write("bad.off", "COFF\n4 4 0\n0 0 0 1.5 0 0\n1 0 0 0 1 0\n0 1 0 0 0 1\n0 0 1 0.2 0.2 0.2\n" + faces);
  EXPECT_THROW(read_mesh(p("bad.off"), nullptr, &st), InputError);

  // PLY: uchar colours and per-vertex coordinates; per-corner texcoord with a TextureFile.
  write("v.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                 "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float texture_u\n"
                 "property float texture_v\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
                 "0 0 0 255 0 0 0 0\n1 0 0 0 255 0 1 0\n0 1 0 0 0 255 0 1\n0 0 1 0 0 0 1 1\n" + faces);
  SurfaceAttributes pv;
  const TriMesh mv = read_mesh(p("v.ply"), nullptr, &pv);
  ASSERT_TRUE(pv.has_colour() && pv.has_uv());
  EXPECT_DOUBLE_EQ(pv.colour(2, 2), 1.0);
  EXPECT_EQ(pv.uv_faces, mv.F);
  write_png(p("t.png"), checker(8, 2, {0, 0, 0}, {255, 255, 255}));
  write("c.ply", "ply\nformat ascii 1.0\ncomment TextureFile t.png\nelement vertex 4\nproperty double x\n"
                 "property double y\nproperty double z\nelement face 4\nproperty list uchar int vertex_indices\n"
                 "property list uchar float texcoord\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
                 "3 0 2 1 6 0 0 0 1 1 0\n3 0 1 3 6 0.5 0.5 1 0 1 1\n3 0 3 2 6 0 0 1 1 0 1\n3 1 2 3 6 1 0 0 1 1 1\n");
  SurfaceAttributes pc;
  read_mesh(p("c.ply"), nullptr, &pc);
  ASSERT_TRUE(pc.has_texture());
  EXPECT_EQ(pc.uv.rows(), 12);
  EXPECT_DOUBLE_EQ(pc.uv(pc.uv_faces(1, 0), 0), 0.5);  // corner 0 of face 1: a seam at vertex 0
}

TEST_F(Attributes, ReorientationKeepsEachCornersCoordinates) {
  TriMesh m = shapes::icosphere(1);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) std::swap(m.F(f, 1), m.F(f, 2));  // all inward
  SurfaceAttributes a;
  spherical_uv(m, a);
  write_mesh(p("inward.obj"), m, &a);
  const LoadedMesh lm = load_and_check_mesh(p("inward.obj"));
  ASSERT_EQ(lm.reoriented_faces, m.num_faces());
  ASSERT_TRUE(lm.attributes.has_uv());
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {  // the same vertex has the same coordinates in its flipped face
      const int kk = k == 0 ? 0 : 3 - k;
      ASSERT_EQ(lm.mesh.F(f, kk), m.F(f, k));
      EXPECT_EQ(lm.attributes.uv.row(lm.attributes.uv_faces(f, kk)), a.uv.row(a.uv_faces(f, k)));
    }
}

// An affine function of position into 0..1 (for colours) on a mesh inside the unit ball.
Eigen::RowVector4d affine_colour(const Eigen::RowVector3d& x) {
  return Eigen::RowVector4d(0.5 + 0.3 * x.x(), 0.5 + 0.2 * x.y() - 0.1 * x.z(), 0.5 + 0.25 * x.z(), 1.0);
}

TEST_F(Attributes, AttributesLinearInPositionAreCarriedExactlyAcrossSeams) {
  const TriMesh a = shapes::icosphere(2);
  TriMesh b = shapes::bumpy_sphere(2, 0.2, 5);
  b.V *= 0.9;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  b.V = b.V * R.transpose();
  auto radial = [](const TriMesh& m) { return Points(m.V.rowwise().normalized()); };
  const OverlayResult o = overlay_spherical_meshes(a, radial(a), b, radial(b));

  SurfaceAttributes aa, ab;
  aa.colour.resize(a.num_vertices(), 4);
  for (int i = 0; i < a.num_vertices(); ++i) aa.colour.row(i) = affine_colour(a.V.row(i));
  spherical_uv(a, aa);  // linear in position inside each face of A (with its own seam branch)
  ab.colour.resize(b.num_vertices(), 4);
  for (int i = 0; i < b.num_vertices(); ++i) ab.colour.row(i) = affine_colour(b.V.row(i));
  const MergedAttributes m = carry_attributes(o, a.F, aa, b.F, ab);

  ASSERT_EQ(m.a.colour.rows(), o.on_a.num_vertices());
  double worst_colour = 0, worst_uv = 0;
  for (int v = 0; v < o.on_a.num_vertices(); ++v) {
    worst_colour = std::max(worst_colour, (m.a.colour.row(v) - affine_colour(o.on_a.V.row(v))).cwiseAbs().maxCoeff());
    worst_colour = std::max(worst_colour, (m.b.colour.row(v) - affine_colour(o.on_b.V.row(v))).cwiseAbs().maxCoeff());
  }
  // Coordinates: inside face g of A they are the affine interpolation of g's corner coordinates,
  // so at a merged corner they equal that interpolation at its position on A.
  ASSERT_EQ(m.a.uv_faces.rows(), o.on_a.num_faces());
  int seam_faces = 0;
  for (int f = 0; f < o.on_a.num_faces(); ++f) {
    const int g = o.face_a[static_cast<size_t>(f)];
    const Eigen::Vector3d p0 = a.V.row(a.F(g, 0)), p1 = a.V.row(a.F(g, 1)), p2 = a.V.row(a.F(g, 2));
    const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
    bool straddles = false;
    for (int k = 0; k < 3; ++k) straddles = straddles || aa.uv(aa.uv_faces(g, k), 0) > 1;
    seam_faces += straddles;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d x = o.on_a.V.row(o.on_a.F(f, k));
      const double l0 = n.dot((p1 - x).cross(p2 - x)) / n.squaredNorm(), l1 = n.dot((p2 - x).cross(p0 - x)) / n.squaredNorm();
      const Eigen::RowVector2d expect = l0 * aa.uv.row(aa.uv_faces(g, 0)) + l1 * aa.uv.row(aa.uv_faces(g, 1)) +
                                        (1 - l0 - l1) * aa.uv.row(aa.uv_faces(g, 2));
      worst_uv = std::max(worst_uv, (m.a.uv.row(m.a.uv_faces(f, k)) - expect).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_GT(seam_faces, 0);  // the seam is crossed by merged faces
  EXPECT_LT(worst_colour, 1e-12);
  EXPECT_LT(worst_uv, 1e-12);
  EXPECT_FALSE(m.b.has_uv());

  // The split for the GPU: every split vertex carries its corners' coordinates, and only seam
  // vertices are split.
  const MorphSurface s = morph_surface(o.on_a.F, o.on_a.V, o.on_b.V, m.a, m.b);
  EXPECT_GT(s.pos_a.rows(), o.on_a.V.rows());
  EXPECT_LT(s.pos_a.rows(), o.on_a.V.rows() + 200);
  for (Eigen::Index f = 0; f < s.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(s.uv_a.row(s.F(f, k)), m.a.uv.row(m.a.uv_faces(f, k)));
      EXPECT_EQ(s.pos_a.row(s.F(f, k)), o.on_a.V.row(o.on_a.F(f, k)));
    }
}

double mean_abs_difference(const std::vector<unsigned char>& x, const std::vector<unsigned char>& y) {
  double s = 0;
  for (size_t i = 0; i < x.size(); ++i) s += std::abs(int(x[i]) - int(y[i]));
  return s / static_cast<double>(x.size());
}

TEST_F(Attributes, FramesAndGlbShowEachShapeWithItsOwnLook) {
  const TriMesh a = shapes::icosphere(3);
  TriMesh b = shapes::bumpy_sphere(2, 0.25, 9);
  auto radial = [](const TriMesh& m) { return Points(m.V.rowwise().normalized()); };
  const OverlayResult o = overlay_spherical_meshes(a, radial(a), b, radial(b));
  SurfaceAttributes aa, ab;
  spherical_uv(a, aa);
  aa.texture = std::make_shared<const Image>(checker(64, 8, {230, 40, 40}, {250, 240, 60}));
  ab.colour.resize(b.num_vertices(), 4);
  for (int i = 0; i < b.num_vertices(); ++i) ab.colour.row(i) = affine_colour(b.V.row(i) * 0.8);
  const MergedAttributes m = carry_attributes(o, a.F, aa, b.F, ab);
  auto normals = [&](const TriMesh& x, bool side_b) {  // the input's own, carried (as the morph does)
    return Points(carry_vertex_values(o, side_b, vertex_normals(x.V, x.F)).rowwise().normalized());
  };
  const MorphSurface merged = morph_surface(o.on_a.F, o.on_a.V, o.on_b.V, m.a, m.b, normals(a, false), normals(b, true));

  RenderOptions opt;
  opt.width = opt.height = 160;
  opt.frames = 2;
  opt.samples = 0;
  render_morph_frames(merged, p("merged"), opt);
  // References: A alone with its texture, B alone with its colours, framed by the same camera (the
  // other shape's vertices are present, unused by any face, so the framing is the same).
  auto reference = [&](bool side_b) {
    const TriMesh& s = side_b ? b : a;
    const int na = a.num_vertices(), nb = b.num_vertices();
    MorphSurface r;
    r.pos_a.resize(na + nb, 3);
    r.pos_a << o.on_a.V.topRows(na), o.on_b.V.middleRows(na, nb);  // A's and B's own vertices
    r.pos_b = r.pos_a;
    r.F = side_b ? Faces(s.F.array() + na) : s.F;
    const SurfaceAttributes& at = side_b ? ab : aa;
    MorphSurface look = morph_surface(r.F, r.pos_a, r.pos_b, [&] {
      SurfaceAttributes x;
      if (at.has_colour()) {
        x.colour = Colours::Zero(na + nb, 4);
        x.colour.middleRows(side_b ? na : 0, s.num_vertices()) = at.colour;
      }
      if (at.has_uv()) x.uv = at.uv, x.uv_faces = at.uv_faces, x.texture = at.texture;
      return x;
    }());
    look.colour_b = look.colour_a, look.uv_b = look.uv_a, look.texture_b = look.texture_a;
    const std::string d = p(side_b ? "ref_b" : "ref_a");
    render_morph_frames(look, d, opt);
    return d;
  };
  auto pixels = [](const std::string& path) { return sm::testing::read_png(path).rgb; };
  const auto m0 = pixels(p("merged/frame_0000.png")), m1 = pixels(p("merged/frame_0001.png"));
  const auto r0 = pixels(reference(false) + "/frame_0000.png"), r1 = pixels(reference(true) + "/frame_0000.png");
  render_morph_frames(o.on_a.F, o.on_a.V, o.on_b.V, p("plain"), opt);
  const auto plain0 = pixels(p("plain/frame_0000.png"));
  EXPECT_LT(mean_abs_difference(m0, r0), 0.5);  // same picture up to the merged faces' rasterization
  EXPECT_LT(mean_abs_difference(m1, r1), 0.5);
  EXPECT_GT(mean_abs_difference(m0, plain0), 10.0);  // and the texture is what makes it
  EXPECT_GT(mean_abs_difference(m0, m1), 10.0);

  // morph.glb: COLOR_0 of A (the checker sampled at the vertices) and a target COLOR_0 to B's colours.
  write_morph_glb(p("m.glb"), merged);
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, p("m.glb"))) << err;
  const tinygltf::Primitive& prim = model.meshes[0].primitives[0];
  ASSERT_TRUE(prim.attributes.count("COLOR_0"));
  ASSERT_TRUE(prim.attributes.count("TEXCOORD_0"));
  ASSERT_TRUE(prim.targets[0].count("COLOR_0"));
  auto floats = [&](int accessor) {
    const tinygltf::Accessor& acc = model.accessors[static_cast<size_t>(accessor)];
    const tinygltf::BufferView& view = model.bufferViews[static_cast<size_t>(acc.bufferView)];
    const float* data = reinterpret_cast<const float*>(model.buffers[0].data.data() + view.byteOffset + acc.byteOffset);
    return std::vector<float>(data, data + acc.count * 4);
  };
  const std::vector<float> base = floats(prim.attributes.at("COLOR_0")), delta = floats(prim.targets[0].at("COLOR_0"));
  const Colours ca = baked_colours(merged, false, opt.colour), cb = baked_colours(merged, true, opt.colour);
  ASSERT_EQ(base.size(), static_cast<size_t>(ca.size()));
  double worst = 0;
  for (Eigen::Index v = 0; v < ca.rows(); ++v)
    for (int c = 0; c < 4; ++c) {
      worst = std::max(worst, std::abs(base[4 * v + c] - ca(v, c)));
      worst = std::max(worst, std::abs(base[4 * v + c] + delta[4 * v + c] - cb(v, c)));
    }
  EXPECT_LT(worst, 1e-6);
  EXPECT_TRUE(ca.allFinite() && cb.allFinite());
  EXPECT_TRUE(std::all_of(base.begin(), base.end(), [](float x) { return std::isfinite(x); }));
  // independently: A's colour at a vertex is the checker sampled at its coordinates, B's its vertex colour
  for (Eigen::Index v = 0; v < merged.pos_a.rows(); v += 37) {
    const Eigen::Vector4d tex = sample_image(*aa.texture, merged.uv_a(v, 0), merged.uv_a(v, 1));
    EXPECT_NEAR(base[4 * v + 0], tex[0], 1e-6) << v;
    EXPECT_NEAR(base[4 * v + 3], 1.0, 1e-6) << v;
    EXPECT_NEAR(base[4 * v + 1] + delta[4 * v + 1], merged.colour_b(v, 1), 1e-6) << v;
  }
}

}  // namespace
