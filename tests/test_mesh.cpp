// Mesh input: every bad-input case is refused with a message naming the file and the problem;
// good inputs (OBJ/OFF/COFF/PLY/STL, polygons, inconsistent orientation) are read as documented.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "errors.hpp"
#include "mesh_io.hpp"
#include "topology.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sm;

class MeshInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("sm_test_mesh_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const std::string p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  // Expects load_and_check_mesh to throw InputError whose message names the file and contains
  // `what`.
  void expect_refused(const std::string& path, const std::string& what) {
    try {
      load_and_check_mesh(path);
      FAIL() << path << " was accepted, expected: " << what;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(path), std::string::npos) << msg;
      EXPECT_NE(msg.find(what), std::string::npos) << "expected '" << what << "' in: " << msg;
    }
  }
  fs::path dir_;
};

const char* kTetraOff = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

TEST_F(MeshInput, ReadsClosedTetrahedron) {
  const auto lm = load_and_check_mesh(write("t.off", kTetraOff));
  EXPECT_EQ(lm.mesh.num_vertices(), 4);
  EXPECT_EQ(lm.mesh.num_faces(), 4);
  EXPECT_TRUE(lm.topology.accepted);
  EXPECT_EQ(lm.topology.genus, 0);
  EXPECT_EQ(lm.topology.edges, 6);
  EXPECT_EQ(lm.reoriented_faces, 0);
}

TEST_F(MeshInput, MissingEmptyAndUnsupported) {
  expect_refused((dir_ / "nope.off").string(), "no such file");
  expect_refused(write("e.off", ""), "empty");
  expect_refused(write("x.xyz", "1 2 3\n"), "unsupported");
  expect_refused(write("g.off", "this is not a mesh\n"), "");
}

TEST_F(MeshInput, TruncatedOff) {
  expect_refused(write("tr.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n"), "truncated");
}

TEST_F(MeshInput, NonFiniteCoordinate) {
  expect_refused(write("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"),
                 "non-finite");
}

TEST_F(MeshInput, IndexOutOfRange) {
  expect_refused(write("oor.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 9\n"),
                 "out of range");
}

TEST_F(MeshInput, RepeatedIndex) {
  expect_refused(write("rep.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 1 3\n"),
                 "repeat a vertex");
}

TEST_F(MeshInput, BoundaryEdges) {
  expect_refused(write("open.off", "OFF\n4 3 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n"),
                 "boundary edge");
}

TEST_F(MeshInput, NonManifoldEdge) {
  // Three tetrahedra-like fins on edge 0-1.
  expect_refused(write("nme.off",
                       "OFF\n5 6 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0 -1 0\n"
                       "3 0 1 2\n3 1 0 3\n3 0 1 4\n3 1 2 3\n3 0 2 3\n3 1 4 0\n"),
                 "non-manifold edge");
}

TEST_F(MeshInput, NonManifoldVertexAndComponents) {
  // Two tetrahedra sharing vertex 0: edges are manifold, vertex 0 is not.
  const std::string two =
      "OFF\n7 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n-1 0 0\n0 -1 0\n0 0 -1\n"
      "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 0 5 4\n3 0 4 6\n3 0 6 5\n3 4 5 6\n";
  expect_refused(write("nmv.off", two), "non-manifold vertex");
  const std::string disjoint =
      "OFF\n8 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 0 0\n6 0 0\n5 1 0\n5 0 1\n"
      "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 4 6 5\n3 4 5 7\n3 4 7 6\n3 5 6 7\n";
  expect_refused(write("two.off", disjoint), "2 connected components");
}

TEST_F(MeshInput, UnusedVertex) {
  expect_refused(write("unused.off", "OFF\n5 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n9 9 9\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"),
                 "used by no face");
}

TEST_F(MeshInput, DuplicateFace) {
  expect_refused(write("dup.off", "OFF\n4 5 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 1 2 3\n"),
                 "duplicate face");
}

TEST_F(MeshInput, GenusOneTorusRefused) {
  // 4 x 4 quad torus, triangulated.
  const int R = 4, S = 4;
  std::string off = "OFF\n" + std::to_string(R * S) + " " + std::to_string(2 * R * S) + " 0\n";
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < S; ++j) {
      double u = 2 * M_PI * i / R, v = 2 * M_PI * j / S;
      off += std::to_string((2 + std::cos(v)) * std::cos(u)) + " " + std::to_string((2 + std::cos(v)) * std::sin(u)) +
             " " + std::to_string(std::sin(v)) + "\n";
    }
  auto id = [&](int i, int j) { return ((i + R) % R) * S + (j + S) % S; };
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < S; ++j) {
      off += "3 " + std::to_string(id(i, j)) + " " + std::to_string(id(i + 1, j)) + " " + std::to_string(id(i + 1, j + 1)) + "\n";
      off += "3 " + std::to_string(id(i, j)) + " " + std::to_string(id(i + 1, j + 1)) + " " + std::to_string(id(i, j + 1)) + "\n";
    }
  expect_refused(write("torus.off", off), "genus 1");
}

TEST_F(MeshInput, NonOrientableSurfacesAreNamedSo) {
  // The 6-vertex projective plane (half an icosahedron, antipodes identified): closed and
  // manifold, Euler characteristic 1, no consistent orientation.
  const std::string rp2 =
      "OFF\n6 10 0\n1 0 0\n0 1 0\n0 0 1\n-1 0 0\n0 -1 0\n0 0 -1\n"
      "3 0 1 2\n3 0 2 3\n3 0 3 4\n3 0 4 5\n3 0 5 1\n3 1 2 4\n3 2 3 5\n3 3 4 1\n3 4 5 2\n3 5 1 3\n";
  const std::string path = write("rp2.off", rp2);
  expect_refused(path, "not orientable");
  const TopologyReport r = analyse_topology(read_mesh(path));
  EXPECT_FALSE(r.orientable);
  EXPECT_EQ(r.boundary_edges + r.nonmanifold_edges + r.nonmanifold_vertices, 0);
  EXPECT_EQ(r.genus, -1);  // not "genus 0", which (2 - 1) / 2 would say
  for (const auto& m : r.problems) EXPECT_EQ(m.find("genus 0 ("), std::string::npos) << m;
  // with an unused vertex as well, both are said
  const TopologyReport u = analyse_topology(read_mesh(write("rp2u.off", "OFF\n7 10 0\n1 0 0\n0 1 0\n0 0 1\n-1 0 0\n0 -1 0\n0 0 -1\n9 9 9\n" +
                                                                          rp2.substr(rp2.find("3 0 1 2")))));
  EXPECT_FALSE(u.orientable);
  EXPECT_EQ(u.problems.size(), 2u);
}

TEST_F(MeshInput, OrientationIsDecidedFarFromTheOrigin) {
  // A correctly oriented tetrahedron moved far away keeps its faces; reversed it is flipped.
  for (double offset : {0.0, 1e6, 1e10, 1e12, 1e13, -1e11}) {
    std::string off = "OFF\n4 4 0\n";
    for (const char* v : {"0 0 0", "1 0 0", "0 1 0", "0 0 1"}) {
      double x, y, z;
      std::sscanf(v, "%lf %lf %lf", &x, &y, &z);
      char line[128];
      std::snprintf(line, sizeof line, "%.17g %.17g %.17g\n", x + offset, y + offset, z - offset);
      off += line;
    }
    const auto good = load_and_check_mesh(write("far.off", off + "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"));
    EXPECT_EQ(good.reoriented_faces, 0) << "offset " << offset;
    EXPECT_TRUE(good.topology.outward) << "offset " << offset;
    EXPECT_GT(signed_volume(good.mesh), 0) << "offset " << offset;
    const auto rev = load_and_check_mesh(write("far_in.off", off + "3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n"));
    EXPECT_EQ(rev.reoriented_faces, 4) << "offset " << offset;
  }
}

TEST(Topology, UnusedVerticesAreNotComponentsAndLargeIndicesAreNotDuplicates) {
  TriMesh t;
  t.V.resize(5, 3);
  t.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 9, 9, 9;
  t.F.resize(4, 3);
  t.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  const TopologyReport r = analyse_topology(t);
  EXPECT_EQ(r.unused_vertices, 1);
  EXPECT_EQ(r.components, 1);
  ASSERT_EQ(r.problems.size(), 1u);  // only the unused vertex: no genus from a shifted V - E + F
  EXPECT_NE(r.problems[0].find("used by no face"), std::string::npos) << r.problems[0];
  EXPECT_EQ(r.genus, -1);
  // faces {0, 1, 2^21 + 5} and {0, 2, 5} packed into one integer with 21 bits per index collide
  TriMesh big;
  big.V = Points::Zero((1 << 21) + 6, 3);
  big.F.resize(2, 3);
  big.F << 0, 1, (1 << 21) + 5, 0, 2, 5;
  EXPECT_EQ(analyse_topology(big).duplicate_faces, 0);
}

TEST_F(MeshInput, QuadsAreTriangulated) {
  const std::string cube =
      "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
      "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
  const auto lm = load_and_check_mesh(write("cube.obj", cube));
  EXPECT_EQ(lm.mesh.num_faces(), 12);
  EXPECT_EQ(lm.read.polygons_triangulated, 6);
  EXPECT_TRUE(lm.topology.accepted);
}

TEST_F(MeshInput, InconsistentAndInwardOrientationAreFixed) {
  // Face 3 reversed: one inconsistent face.
  const auto lm = load_and_check_mesh(
      write("incons.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 3 2 1\n"));
  EXPECT_EQ(lm.reoriented_faces, 1);
  EXPECT_FALSE(lm.topology.outward);
  // All reversed (inward): every face flipped.
  const auto in = load_and_check_mesh(
      write("inward.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n"));
  EXPECT_EQ(in.reoriented_faces, 4);
  // Result is outward: positive signed volume.
  double vol = 0;
  for (int f = 0; f < 4; ++f) {
    Eigen::Vector3d a = in.mesh.V.row(in.mesh.F(f, 0)), b = in.mesh.V.row(in.mesh.F(f, 1)), c = in.mesh.V.row(in.mesh.F(f, 2));
    vol += a.dot(b.cross(c));
  }
  EXPECT_GT(vol, 0);
}

TEST_F(MeshInput, CoffPlyAndStl) {
  auto a = load_and_check_mesh(write("c.off",
                                     "COFF\n4 4 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n0 0 1 9 9 9 255\n"
                                     "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"));
  EXPECT_EQ(a.mesh.num_vertices(), 4);
  auto b = load_and_check_mesh(write("p.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                                     "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
                                     "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"));
  EXPECT_EQ(b.mesh.num_faces(), 4);
  const char* stl =
      "solid t\n"
      "facet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\n"
      "facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\n"
      "facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\n"
      "facet normal 1 1 1\nouter loop\nvertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\n"
      "endsolid t\n";
  auto c = load_and_check_mesh(write("s.stl", stl));
  EXPECT_EQ(c.mesh.num_vertices(), 4) << "STL vertices must be merged by position";
  EXPECT_EQ(c.mesh.num_faces(), 4);
}

// The octahedron as OFF text, with `faces_tail` after its 8 faces.
std::string octa_off(const std::string& faces_tail = "") {
  return "OFF\n6 8 0\n1 0 0\n-1 0 0\n0 1 0\n0 -1 0\n0 0 1\n0 0 -1\n"
         "3 0 2 4\n3 2 1 4\n3 1 3 4\n3 3 0 4\n3 2 0 5\n3 1 2 5\n3 3 1 5\n3 0 3 5\n" + faces_tail;
}

TEST_F(MeshInput, OffIsReadStrictly) {
  EXPECT_EQ(load_and_check_mesh(write("ok.off", octa_off())).mesh.num_faces(), 8);
  // counts on the header line, comment lines, a face colour after the indices: valid OFF
  std::string v = octa_off();
  v.replace(0, 10, "OFF 6 8 0\n# a comment\n");
  for (size_t at = v.find("3 0 2 4\n"); at != std::string::npos; at = std::string::npos) v.insert(at + 7, " 255 0 0");
  EXPECT_EQ(load_and_check_mesh(write("variants.off", v)).mesh.num_faces(), 8);
  expect_refused(write("after.off", octa_off("3 0 2 5\n")), "data after the 8 declared faces");
  std::string cut = octa_off();
  cut.resize(cut.size() - 3);  // "3 0 3 5\n" -> "3 0 3"
  expect_refused(write("cut.off", cut + "\n"), "declares 3 corners but lists 2");
  std::string letter = octa_off();
  letter.replace(letter.find("3 0 2 4"), 7, "3 0 x 4");
  expect_refused(write("letter.off", letter), "malformed vertex index 'x'");
  expect_refused(write("huge.off", "OFF\n2000000000 8 0\n1 0 0\n"), "impossible in a file of");
  expect_refused(write("4d.off", "4OFF\n6 8 0\n"), "not supported");
}

TEST_F(MeshInput, ObjFacesAreNeverDropped) {
  const std::string v = "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n";
  const std::string f = "f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
  EXPECT_EQ(load_and_check_mesh(write("ok.obj", v + f)).mesh.num_faces(), 8);
  // negative (relative) indices and v/vt/vn corners
  EXPECT_EQ(load_and_check_mesh(write("rel.obj", v + "vt 0 0\nvn 0 0 1\nf -6/1/1 -4/1/1 -2/-1/1\n" + f.substr(8))).mesh.num_faces(), 8);
  EXPECT_EQ(load_and_check_mesh(write("vn.obj", v + "vn 0 0 1\nf -6//1 -4//1 -2//1\n" + f.substr(8))).mesh.num_faces(), 8);
  // texture coordinate references are checked like vertex references
  expect_refused(write("vt.obj", v + "f -6/1/1 -4//2 -2\n" + f.substr(8)), "texture coordinate 1, out of range");
  expect_refused(write("vt2.obj", v + "vt 0 0\nf 1/1 3 5\n" + f.substr(8)), "some corners only");
  expect_refused(write("two.obj", v + f + "f 1 2\n"), "2 corners");
  expect_refused(write("zero.obj", v + "f 0 3 5\n" + f.substr(8)), "OBJ indices start at 1");
  expect_refused(write("float.obj", v + "f 1 3.5 5\n" + f.substr(8)), "malformed vertex index '3.5'");
  expect_refused(write("repeat.obj", v + f + "f 1 2 2\n"), "repeat a vertex");
  expect_refused(write("range.obj", v + f + "f 1 2 7\n"), "out of range (1..6)");
}

// Binary PLY of the octahedron: float x y z, uchar-count int-index faces.
std::string octa_ply_binary(bool big_endian, int extra_bytes = 0, int cut = 0) {
  std::string h = std::string("ply\nformat ") + (big_endian ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\nelement face 8\n"
                  "property list uchar int vertex_indices\nend_header\n";
  auto put = [&](const void* p, size_t n) {
    const char* c = static_cast<const char*>(p);
    std::string b(c, n);
    const std::uint16_t one = 1;
    const bool little = *reinterpret_cast<const char*>(&one) == 1;
    if (big_endian == little) std::reverse(b.begin(), b.end());
    h += b;
  };
  const float P[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const auto& q : P)
    for (float x : q) put(&x, 4);
  const int F[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (const auto& t : F) {
    h += char(3);
    for (int i : t) put(&i, 4);
  }
  h += std::string(extra_bytes, '\0');
  h.resize(h.size() - cut);
  return h;
}

TEST_F(MeshInput, BinaryPlyIsWalkedExactly) {
  EXPECT_EQ(load_and_check_mesh(write("le.ply", octa_ply_binary(false))).mesh.num_faces(), 8);
  const auto be = load_and_check_mesh(write("be.ply", octa_ply_binary(true)));
  EXPECT_EQ(be.mesh.num_faces(), 8);
  EXPECT_EQ(be.mesh.V(1, 0), -1.0);
  expect_refused(write("extra.ply", octa_ply_binary(false, 5)), "5 bytes after the declared elements");
  expect_refused(write("cut.ply", octa_ply_binary(false, 0, 3)), "truncated");
  std::string noend = octa_ply_binary(false);
  noend = noend.substr(0, noend.find("end_header"));
  expect_refused(write("noend.ply", noend), "no end_header");
  expect_refused(write("cuthead.ply", octa_ply_binary(false).substr(0, 60)), "");
}

TEST_F(MeshInput, StlSizesAndStructureAreChecked) {
  // binary: 80-byte header (here one that begins like an ASCII STL), facet count, 50 bytes per facet
  std::string b = "solid binary STL, facet data follows";
  b.resize(80, ' ');
  const std::uint32_t n = 4;
  b.append(reinterpret_cast<const char*>(&n), 4);
  const float T[4][3][3] = {{{0, 0, 0}, {0, 1, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}},
                            {{0, 0, 0}, {0, 0, 1}, {0, 1, 0}}, {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  for (const auto& t : T) {
    b.append(12, '\0');
    b.append(reinterpret_cast<const char*>(&t[0][0]), 36);
    b.append(2, '\0');
  }
  const auto m = load_and_check_mesh(write("b.stl", b));
  EXPECT_EQ(m.mesh.num_vertices(), 4) << "facet corners merged by position";
  expect_refused(write("short.stl", b.substr(0, b.size() - 10)), "truncated or corrupt");
  expect_refused(write("open.stl", "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"), "truncated ASCII STL");
}

TEST_F(MeshInput, CoordinatesOutOfDoubleRangeForAreas) {
  std::string big = octa_off();
  big.replace(big.find("1 0 0\n"), 5, "1e200 0 0");
  expect_refused(write("big.off", big), "exceed 1e75");
  expect_refused(write("point.off", "OFF\n4 4 0\n1 1 1\n1 1 1\n1 1 1\n1 1 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"),
                 "every vertex is at the same point");
}

TEST_F(MeshInput, WriteRoundTripIsBitExact) {
  TriMesh m = load_and_check_mesh(write("t.off", kTetraOff)).mesh;
  m.V.row(1) << 0.1234567890123456789, 1.0 / 3.0, std::sqrt(2.0);
  for (const std::string ext : {".obj", ".off", ".ply"}) {
    const std::string p = (dir_ / ("rt" + ext)).string();
    write_mesh(p, m);
    TriMesh r = read_mesh(p);
    ASSERT_EQ(r.V.rows(), 4) << ext;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(r.V(1, k), m.V(1, k)) << ext << " coordinate " << k;
    EXPECT_EQ(r.F, m.F) << ext;
  }
}

TEST_F(MeshInput, WriteToMissingDirectoryFailsWithoutPartialFile) {
  TriMesh m = load_and_check_mesh(write("t.off", kTetraOff)).mesh;
  EXPECT_THROW(write_mesh((dir_ / "no/such/dir/out.obj").string(), m), IOError);
  EXPECT_THROW(write_mesh((dir_ / "out.xyz").string(), m), IOError);
  EXPECT_FALSE(fs::exists(dir_ / "out.xyz"));
}

}  // namespace
