// sm_correspondence: the measuring side of feature-based morphing. Ground-truth pairs (a mesh A
// and a moved, deformed, re-meshed copy B with, for every vertex of A, where it lies on B), the
// error of a morph's correspondence against such a truth, and the quality of a morph's
// intermediate shapes (self-intersections, flipped faces, area change) without looking at it.
//
//   sm_correspondence make-truth A -o B_OUT --truth TRUTH.csv [--seed N] [--rotate DEG]
//                     [--translate FRAC] [--deform AMP] [--remesh none|subdivide|decimate:N] [--json INFO]
//   sm_correspondence make-truth-closest A B --truth TRUTH.csv [--align none|pca] [--json INFO]
//   sm_correspondence error A B --truth TRUTH.csv (--morph DIR | --map A_ON_B.csv)
//                     [--landmarks FILE] [--json OUT]
//   sm_correspondence quality --morph DIR [--t 0.25,0.5,0.75] [--json OUT]
//
// A truth (and a map) file is CSV with the header `vertex,face,u,v,w`: one row per vertex of A
// (each exactly once), the face of B it lies in and barycentric coordinates of that face's three
// corners (in the face's order), summing to 1.
//
// Exit codes: 0 done; 1 usage (bad arguments, an output that is an input); 2 bad input (missing,
// unreadable or malformed file, named with the line; counts that do not match; a B that is not a
// valid closed genus-0 mesh); 4 an output that cannot be written. Outputs are written to a
// temporary name and renamed into place, so a failure leaves none.
//
// CGAL (AABB tree for closest points, self-intersection tests) is confined to this file.
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "atomic_file.hpp"
#include "backend_options.hpp"
#include "decimate.hpp"
#include "errors.hpp"
#include "experiment_common.hpp"
#include "mesh.hpp"
#include "mesh_io.hpp"
#include "pipeline.hpp"  // check_output_file, same_file
#include "topology.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using sm::Faces;
using sm::Points;
using sm::TriMesh;
using Eigen::Vector3d;

constexpr int kOk = 0, kUsage = 1, kBadInput = 2, kBadOutput = 4;

/// A usage error (exit 1) found after CLI11's own parsing.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = K::Point_3;
using Triangle3 = K::Triangle_3;
using TriIter = std::vector<Triangle3>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, TriIter>;
using AabbTree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
using SurfaceMesh = CGAL::Surface_mesh<Point3>;

std::string fmt17(double x) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}
std::string fmt(const char* f, double x) {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

// ---------------------------------------------------------------------------------------------
// Output files: checked before any work, written to a temporary name and renamed into place.

// check_output_file and same_file: pipeline.hpp; write_text_file: atomic_file.hpp.
using sm::check_output_file;
using sm::same_file;
void write_text_atomically(const std::string& path, const std::string& text) { sm::write_text_file(path, text); }

void write_json_atomically(const std::string& path, const json& j) {
  write_text_atomically(path, j.dump(2, ' ', false, json::error_handler_t::replace) + "\n");
}

// ---------------------------------------------------------------------------------------------
// Meshes and barycentric positions.

/// A mesh by path or gen: spec, checked (closed, manifold, genus 0; faces oriented outward).
sm::LoadedMesh load_checked(const std::string& spec) { return sm::load_mesh_spec(spec); }

/// A mesh file read as it is (no topology check): the merged meshes of a morph.
TriMesh read_plain(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw sm::InputError(path + ": no such file");
  return sm::read_mesh(path);
}

double total_area(const TriMesh& m) { return sm::face_areas(m.V, m.F).sum(); }

double bbox_diagonal(const Points& V) {
  if (V.rows() == 0) return 0;
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

struct BaryPoint {
  int face = -1;
  double u = 0, v = 0, w = 0;
};

Vector3d position(const TriMesh& m, const BaryPoint& b) {
  return b.u * m.V.row(m.F(b.face, 0)).transpose() + b.v * m.V.row(m.F(b.face, 1)).transpose() +
         b.w * m.V.row(m.F(b.face, 2)).transpose();
}

/// Barycentric coordinates of p (a point of the triangle's plane, e.g. a closest point) in the
/// triangle (a, b, c), clamped to the triangle and normalised to sum 1.
void barycentric(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c, double* u, double* v,
                 double* w) {
  const Vector3d e0 = b - a, e1 = c - a, ep = p - a;
  const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1), d20 = ep.dot(e0), d21 = ep.dot(e1);
  const double den = d00 * d11 - d01 * d01;
  double bv = 0, bw = 0;
  if (den > 0 && std::isfinite(den)) {
    bv = (d11 * d20 - d01 * d21) / den;
    bw = (d00 * d21 - d01 * d20) / den;
  } else {  // a degenerate face: the nearest corner
    const double da = (p - a).squaredNorm(), db = (p - b).squaredNorm(), dc = (p - c).squaredNorm();
    bv = db < da && db <= dc ? 1 : 0;
    bw = dc < da && dc < db ? 1 : 0;
  }
  double bu = 1 - bv - bw;
  bu = std::max(0.0, bu), bv = std::max(0.0, bv), bw = std::max(0.0, bw);
  const double s = bu + bv + bw;
  if (s > 0) bu /= s, bv /= s, bw /= s;
  else bu = 1, bv = 0, bw = 0;
  *u = bu, *v = bv, *w = bw;
}

/// Closest points on a mesh (CGAL's AABB tree of its triangles).
class ClosestPoint {
 public:
  explicit ClosestPoint(const TriMesh& m) : mesh_(m) {
    tris_.reserve(m.num_faces());
    for (int f = 0; f < m.num_faces(); ++f) tris_.emplace_back(pt(m.F(f, 0)), pt(m.F(f, 1)), pt(m.F(f, 2)));
    tree_.insert(tris_.cbegin(), tris_.cend());
    tree_.accelerate_distance_queries();
  }
  /// The closest point of the mesh to q as a face and barycentric coordinates; *dist its distance.
  BaryPoint query(const Vector3d& q, double* dist) const {
    const Point3 qp(q.x(), q.y(), q.z());
    const auto [cp, it] = tree_.closest_point_and_primitive(qp);
    BaryPoint b;
    b.face = static_cast<int>(it - tris_.cbegin());
    const Vector3d c(cp.x(), cp.y(), cp.z());
    const auto corner = [&](int k) { return Vector3d(mesh_.V.row(mesh_.F(b.face, k)).transpose()); };
    barycentric(c, corner(0), corner(1), corner(2), &b.u, &b.v, &b.w);
    if (dist) *dist = (position(mesh_, b) - q).norm();
    return b;
  }

 private:
  Point3 pt(int v) const { return Point3(mesh_.V(v, 0), mesh_.V(v, 1), mesh_.V(v, 2)); }
  const TriMesh& mesh_;
  std::vector<Triangle3> tris_;
  AabbTree tree_;
};

SurfaceMesh to_surface_mesh(const TriMesh& m, const std::string& name) {
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> vi(m.num_vertices());
  for (int v = 0; v < m.num_vertices(); ++v) vi[v] = sm.add_vertex(Point3(m.V(v, 0), m.V(v, 1), m.V(v, 2)));
  for (int f = 0; f < m.num_faces(); ++f) {
    const auto fi = sm.add_face(vi[m.F(f, 0)], vi[m.F(f, 1)], vi[m.F(f, 2)]);
    if (fi == SurfaceMesh::null_face())
      throw sm::InputError(name + ": face " + std::to_string(f) +
                           " cannot be added to a manifold surface (non-manifold or inconsistently oriented faces)");
  }
  return sm;
}

struct SelfIntersections {
  long intersecting = 0;      ///< pairs of faces sharing no vertex whose triangles intersect (exactly)
  long adjacent_overlaps = 0; ///< pairs sharing a vertex or edge that intersect beyond it (folds)
  long degenerate_faces = 0;  ///< faces whose corners are exactly collinear
  long intersecting_without_slivers = -1;  ///< intersecting pairs of which neither face is a sliver (-1: not asked)
  json to_json() const {
    json j = {{"intersecting_pairs", intersecting}, {"adjacent_overlaps", adjacent_overlaps},
              {"degenerate_faces", degenerate_faces}};
    if (intersecting_without_slivers >= 0) j["intersecting_pairs_without_slivers"] = intersecting_without_slivers;
    return j;
  }
};

/// CGAL's exact self-intersection test (filtered exact predicates on the double positions) on a
/// Surface_mesh whose face i is the mesh's face i, classified by adjacency.
/// sliver (optional): per face, true for a sliver, for intersecting_without_slivers.
SelfIntersections count_self_intersections(const SurfaceMesh& smesh, const Faces& F,
                                           const std::vector<char>* sliver = nullptr) {
  std::vector<std::pair<SurfaceMesh::Face_index, SurfaceMesh::Face_index>> pairs;
  CGAL::Polygon_mesh_processing::self_intersections(smesh, std::back_inserter(pairs));
  SelfIntersections r;
  if (sliver) r.intersecting_without_slivers = 0;
  for (const auto& [fa, fb] : pairs) {
    const int a = static_cast<int>(fa.idx()), b = static_cast<int>(fb.idx());
    if (a == b) {
      ++r.degenerate_faces;
      continue;
    }
    bool share = false;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) share = share || F(a, i) == F(b, j);
    (share ? r.adjacent_overlaps : r.intersecting) += 1;
    if (!share && sliver && !(*sliver)[a] && !(*sliver)[b]) ++r.intersecting_without_slivers;
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// Barycentric CSV files (truth, maps) and landmark files.

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

bool parse_index(const std::string& s, long* out) {
  if (s.empty() || s.size() > 12 || s.find_first_not_of("0123456789") != std::string::npos) return false;
  *out = std::stol(s);
  return true;
}

void write_bary_csv(const std::string& path, const std::vector<BaryPoint>& rows) {
  std::string text = "vertex,face,u,v,w\n";
  text.reserve(rows.size() * 80);
  for (size_t i = 0; i < rows.size(); ++i)
    text += std::to_string(i) + "," + std::to_string(rows[i].face) + "," + fmt17(rows[i].u) + "," + fmt17(rows[i].v) +
            "," + fmt17(rows[i].w) + "\n";
  write_text_atomically(path, text);
}

/// Reads a `vertex,face,u,v,w` file: exactly one row for every vertex 0..num_a-1 of A, faces of B
/// (num_faces_b), barycentric coordinates each in [-1e-6, 1 + 1e-6] summing to 1 within 1e-6.
/// Throws InputError "PATH:LINE: problem".
std::vector<BaryPoint> read_bary_csv(const std::string& path, int num_a, int num_faces_b) {
  std::ifstream in(path);
  std::error_code ec;
  if (!fs::exists(path, ec)) throw sm::InputError(path + ": no such file");
  if (!in) throw sm::InputError(path + ": cannot be read");
  std::vector<BaryPoint> rows(num_a);
  std::vector<int> line_of(num_a, 0);
  std::string line;
  int lineno = 0;
  bool header = false;
  long count = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty()) continue;
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    if (!header) {
      std::string h;
      for (char c : t)
        if (c != ' ' && c != '\t') h += c;
      if (h != "vertex,face,u,v,w") throw sm::InputError(where + "expected the header 'vertex,face,u,v,w', got '" + t + "'");
      header = true;
      continue;
    }
    std::vector<std::string> f;
    std::stringstream ss(t);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(trim(x));
    if (!t.empty() && t.back() == ',') f.push_back("");
    if (f.size() != 5) throw sm::InputError(where + "expected 5 fields 'vertex,face,u,v,w', got " + std::to_string(f.size()));
    long vtx = 0, face = 0;
    if (!parse_index(f[0], &vtx) || vtx >= num_a)
      throw sm::InputError(where + "vertex '" + f[0] + "' is not an index of A's " + std::to_string(num_a) + " vertices");
    if (!parse_index(f[1], &face) || face >= num_faces_b)
      throw sm::InputError(where + "face '" + f[1] + "' is not an index of B's " + std::to_string(num_faces_b) + " faces");
    double b[3];
    for (int k = 0; k < 3; ++k)
      if (!sm::parse_decimal(f[2 + k], &b[k]) || b[k] < -1e-6 || b[k] > 1 + 1e-6)
        throw sm::InputError(where + "barycentric coordinate '" + f[2 + k] + "' is not a number in [0, 1]");
    if (std::abs(b[0] + b[1] + b[2] - 1) > 1e-6)
      throw sm::InputError(where + "barycentric coordinates sum to " + fmt("%.9g", b[0] + b[1] + b[2]) + ", not 1");
    if (line_of[vtx] != 0)
      throw sm::InputError(where + "vertex " + std::to_string(vtx) + " repeated (first on line " +
                           std::to_string(line_of[vtx]) + ")");
    line_of[vtx] = lineno;
    rows[vtx] = BaryPoint{static_cast<int>(face), b[0], b[1], b[2]};
    ++count;
  }
  if (in.bad()) throw sm::InputError(path + ": read error");
  if (!header) throw sm::InputError(path + ": empty (expected the header 'vertex,face,u,v,w')");
  if (count != num_a) {
    int missing = 0;
    while (line_of[missing] != 0) ++missing;
    throw sm::InputError(path + ": " + std::to_string(count) + " rows for A's " + std::to_string(num_a) +
                         " vertices (vertex " + std::to_string(missing) + " missing; is it a file for this A?)");
  }
  return rows;
}

/// `vertex_of_A vertex_of_B` per line; `#` starts a comment; blank lines skipped.
std::vector<std::pair<int, int>> read_landmarks(const std::string& path, int num_a, int num_b) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw sm::InputError(path + ": no such file");
  std::ifstream in(path);
  if (!in) throw sm::InputError(path + ": cannot be read");
  std::vector<std::pair<int, int>> out;
  std::map<int, int> seen;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    const std::string t = trim(hash == std::string::npos ? line : line.substr(0, hash));
    if (t.empty()) continue;
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    std::stringstream ss(t);
    std::vector<std::string> f;
    for (std::string x; ss >> x;) f.push_back(x);
    if (f.size() != 2) throw sm::InputError(where + "expected 'vertex_of_A vertex_of_B', got '" + t + "'");
    long a = 0, b = 0;
    if (!parse_index(f[0], &a) || a >= num_a)
      throw sm::InputError(where + "'" + f[0] + "' is not an index of A's " + std::to_string(num_a) + " vertices");
    if (!parse_index(f[1], &b) || b >= num_b)
      throw sm::InputError(where + "'" + f[1] + "' is not an index of B's " + std::to_string(num_b) + " vertices");
    if (seen.count(static_cast<int>(a)))
      throw sm::InputError(where + "vertex " + f[0] + " of A repeated (first on line " + std::to_string(seen[a]) + ")");
    seen[static_cast<int>(a)] = lineno;
    out.emplace_back(static_cast<int>(a), static_cast<int>(b));
  }
  if (in.bad()) throw sm::InputError(path + ": read error");
  if (out.empty()) throw sm::InputError(path + ": no landmarks");
  return out;
}

// ---------------------------------------------------------------------------------------------
// Seeded randomness (the engine's raw output, so a seed gives the same pair with any library).

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : e_(seed) {}
  double uniform() { return static_cast<double>(e_() >> 11) * 0x1.0p-53; }  // [0, 1)
  std::uint64_t below(std::uint64_t n) {  // [0, n), unbiased
    const std::uint64_t lim = UINT64_MAX - UINT64_MAX % n;
    std::uint64_t x;
    do x = e_();
    while (x >= lim);
    return x % n;
  }
  Vector3d unit_vector() {
    for (;;) {
      const Vector3d v(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1);
      const double n = v.norm();
      if (n > 1e-3 && n <= 1) return v / n;
    }
  }
  /// A permutation of 0..n-1 that is not the identity (for n >= 2).
  std::vector<int> permutation(int n) {
    std::vector<int> p(n);
    std::iota(p.begin(), p.end(), 0);
    for (int i = n - 1; i > 0; --i) std::swap(p[i], p[below(static_cast<std::uint64_t>(i) + 1)]);
    bool identity = true;
    for (int i = 0; i < n && identity; ++i) identity = p[i] == i;
    if (identity && n >= 2) std::swap(p[0], p[1]);
    return p;
  }

 private:
  std::mt19937_64 e_;
};

// ---------------------------------------------------------------------------------------------
// make-truth

/// One shear wave p -> p + amplitude sin(omega k.p + phase) d with d perpendicular to k: k.p is
/// unchanged and each plane k.p = const is translated along d, so the map is a bijection of space
/// with Jacobian determinant 1 (orientation- and volume-preserving): a closed embedded surface
/// stays closed and embedded.
struct ShearWave {
  Vector3d k, d;
  double omega = 0, phase = 0, amplitude = 0;
  Vector3d apply(const Vector3d& p) const { return p + amplitude * std::sin(omega * k.dot(p) + phase) * d; }
  json to_json() const {
    return {{"k", {k.x(), k.y(), k.z()}}, {"d", {d.x(), d.y(), d.z()}}, {"omega", omega}, {"phase", phase},
            {"amplitude", amplitude}};
  }
};

/// Midpoint 1-to-4 subdivision: vertices 0..V-1 kept (same positions), then one per edge at its midpoint.
TriMesh midpoint_subdivide(const TriMesh& m) {
  const auto edges = sm::mesh_edges(m.F);
  const int nv = m.num_vertices();
  std::map<std::pair<int, int>, int> id;
  TriMesh s;
  s.V.resize(nv + static_cast<int>(edges.size()), 3);
  s.V.topRows(nv) = m.V;
  for (size_t e = 0; e < edges.size(); ++e) {
    id[{edges[e][0], edges[e][1]}] = nv + static_cast<int>(e);
    s.V.row(nv + static_cast<int>(e)) = 0.5 * (m.V.row(edges[e][0]) + m.V.row(edges[e][1]));
  }
  const auto mid = [&](int a, int b) { return id.at({std::min(a, b), std::max(a, b)}); };
  s.F.resize(4 * m.num_faces(), 3);
  for (int f = 0; f < m.num_faces(); ++f) {
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    s.F.row(4 * f + 0) << a, ab, ca;
    s.F.row(4 * f + 1) << b, bc, ab;
    s.F.row(4 * f + 2) << c, ca, bc;
    s.F.row(4 * f + 3) << ab, bc, ca;
  }
  return s;
}

/// The mesh with its vertices renumbered (new index of old vertex v: perm[v]) and its faces in a
/// shuffled order (corners kept in order, so orientation is unchanged).
TriMesh shuffle(const TriMesh& m, const std::vector<int>& perm, const std::vector<int>& face_perm) {
  TriMesh s;
  s.V.resize(m.num_vertices(), 3);
  s.F.resize(m.num_faces(), 3);
  for (int v = 0; v < m.num_vertices(); ++v) s.V.row(perm[v]) = m.V.row(v);
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) s.F(face_perm[f], k) = perm[m.F(f, k)];
  return s;
}

struct MakeTruthArgs {
  std::string a, b_out, truth, json_out, remesh = "none";
  long seed = 1;
  double rotate_deg = 30, translate = 0.1, deform = 0.05;
};

int cmd_make_truth(const MakeTruthArgs& args) {
  // arguments
  std::string mode = args.remesh;
  long target = 0;
  if (mode.rfind("decimate:", 0) == 0) {
    target = sm::parse_integer_arg("--remesh decimate:N", mode.substr(9), 4, 100000000);
    mode = "decimate";
  } else if (mode != "none" && mode != "subdivide") {
    throw UsageError("--remesh expects none, subdivide or decimate:N, got '" + args.remesh + "'");
  }
  if (!sm::is_writable_mesh_extension(args.b_out)) throw UsageError(args.b_out + ": -o expects a .obj, .off or .ply file");
  for (const std::string& o : {args.b_out, args.truth, args.json_out})
    if (!o.empty() && !sm::is_generated_spec(args.a) && same_file(o, args.a))
      throw UsageError("refusing to overwrite the input " + args.a + " with an output");
  if (same_file(args.b_out, args.truth) || (!args.json_out.empty() && (same_file(args.json_out, args.truth) ||
                                                                       same_file(args.json_out, args.b_out))))
    throw UsageError("the outputs must be different files");
  try {
    check_output_file(args.b_out);
    check_output_file(args.truth);
    if (!args.json_out.empty()) check_output_file(args.json_out);
  } catch (const sm::IOError& e) {
    std::cerr << "sm_correspondence: " << e.what() << "\n";
    return kBadOutput;
  }

  const sm::LoadedMesh la = load_checked(args.a);
  const TriMesh& A = la.mesh;
  const int nA = A.num_vertices();
  if (mode == "decimate" && target > nA)
    throw UsageError("--remesh decimate:" + std::to_string(target) + " asks for more vertices than A's " +
                     std::to_string(nA));

  Rng rng(static_cast<std::uint64_t>(args.seed));
  const double extent = bbox_diagonal(A.V);
  const Vector3d centre = 0.5 * (A.V.colwise().maxCoeff() + A.V.colwise().minCoeff()).transpose();
  // the deformation: two shear waves of one wavelength across A's bounding-box diagonal
  ShearWave waves[2];
  for (auto& w : waves) {
    w.k = rng.unit_vector();
    Vector3d d = rng.unit_vector();
    d = d - d.dot(w.k) * w.k;
    while (d.norm() < 1e-3) {
      d = rng.unit_vector();
      d = d - d.dot(w.k) * w.k;
    }
    w.d = d.normalized();
    w.omega = 2 * M_PI / extent;
    w.phase = 2 * M_PI * rng.uniform();
    w.amplitude = args.deform * extent;
  }
  const auto deform = [&](const Points& V) {
    Points D(V.rows(), 3);
    for (int i = 0; i < V.rows(); ++i) {
      Vector3d p = V.row(i).transpose();
      for (const auto& w : waves) p = w.apply(p);
      D.row(i) = p.transpose();
    }
    return D;
  };
  // the rigid motion: rotation by rotate_deg about a seeded axis through A's bounding-box centre,
  // then a translation of translate * extent in a seeded direction
  const Vector3d axis = rng.unit_vector();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(args.rotate_deg * M_PI / 180, axis).toRotationMatrix();
  const Vector3d shift = args.translate * extent * rng.unit_vector();

  // B in the deformed frame, with its final (shuffled) connectivity, and the truth
  TriMesh B;
  std::vector<BaryPoint> truth(nA);
  json truth_info;
  if (mode == "none" || mode == "subdivide") {
    TriMesh M = mode == "none" ? A : midpoint_subdivide(A);  // A's vertex i is M's vertex i
    M.V = deform(M.V);
    const auto perm = rng.permutation(M.num_vertices());
    const auto fperm = rng.permutation(M.num_faces());
    B = shuffle(M, perm, fperm);
    // vertex perm[i] of B, as a corner of one of its faces
    std::vector<int> face_of(B.num_vertices(), -1), corner_of(B.num_vertices(), -1);
    for (int f = 0; f < B.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if (face_of[B.F(f, k)] < 0) face_of[B.F(f, k)] = f, corner_of[B.F(f, k)] = k;
    for (int i = 0; i < nA; ++i) {
      const int v = perm[i];
      truth[i] = BaryPoint{face_of[v], corner_of[v] == 0 ? 1.0 : 0.0, corner_of[v] == 1 ? 1.0 : 0.0,
                           corner_of[v] == 2 ? 1.0 : 0.0};
    }
    truth_info = {{"kind", "exact: A's vertex i is a vertex of B (a corner of the face given)"}};
  } else {
    TriMesh D{deform(A.V), A.F};
    sm::DecimateOptions dopt;
    dopt.target_vertices = static_cast<int>(target);
    const sm::DecimateResult dr = sm::decimate_to_vertices(D, dopt);
    const auto perm = rng.permutation(dr.mesh.num_vertices());
    const auto fperm = rng.permutation(dr.mesh.num_faces());
    B = shuffle(dr.mesh, perm, fperm);
    // truth: the closest point of the deformed vertex on the decimated deformed surface, taken in the
    // deformed frame before the rigid motion (which keeps faces and barycentric coordinates)
    const ClosestPoint cp(B);
    std::vector<double> dist(nA);
    int on_vertex = 0;
    for (int i = 0; i < nA; ++i) {
      truth[i] = cp.query(D.V.row(i).transpose(), &dist[i]);
      if (dist[i] == 0) ++on_vertex;
    }
    const double scale = std::sqrt(total_area(B));
    std::vector<double> sorted = dist;
    std::sort(sorted.begin(), sorted.end());
    truth_info = {{"kind",
                   "closest point of A's deformed vertex on the decimated deformed surface (deformed frame, "
                   "before the rigid motion)"},
                  {"closest_distance_mean_over_sqrt_area", std::accumulate(dist.begin(), dist.end(), 0.0) / nA / scale},
                  {"closest_distance_max_over_sqrt_area", sorted.back() / scale},
                  {"vertices_at_distance_0", on_vertex},
                  {"decimation_collapses", dr.collapses},
                  {"decimation_guard_relaxations", dr.guard_relaxations}};
  }
  for (int i = 0; i < B.num_vertices(); ++i) {
    const Vector3d p = B.V.row(i).transpose();
    B.V.row(i) = (R * (p - centre) + centre + shift).transpose();
  }

  // B must be a valid input: closed, manifold, genus 0, outward, and not self-intersecting where A is not
  const sm::TopologyReport tr = sm::analyse_topology(B);
  if (!tr.accepted || tr.genus != 0 || !tr.outward) {
    std::string why;
    for (const auto& p : tr.problems) why += "; " + p;
    if (tr.accepted && !tr.outward) why += "; faces oriented inward";
    throw sm::InputError("the generated B is not a valid closed genus-0 mesh (" + why.substr(std::min<size_t>(2, why.size())) +
                         "); nothing written");
  }
  const long si_a = count_self_intersections(to_surface_mesh(A, args.a), A.F).intersecting;
  const long si_b = count_self_intersections(to_surface_mesh(B, "B"), B.F).intersecting;
  if (si_b > 0 && si_a == 0)
    throw sm::InputError("the deformation made B self-intersect (" + std::to_string(si_b) +
                         " face pairs) where A does not; lower --deform. Nothing written");

  // outputs: the truth to a temporary name first, B (written atomically), then the truth renamed
  write_bary_csv(args.truth, truth);
  try {
    sm::write_mesh(args.b_out, B);
  } catch (...) {
    std::error_code ec;
    fs::remove(args.truth, ec);
    throw;
  }
  json info = {{"command", "make-truth"},
               {"a", args.a},
               {"b", args.b_out},
               {"truth", args.truth},
               {"seed", args.seed},
               {"remesh", args.remesh},
               {"a_vertices", nA},
               {"a_faces", A.num_faces()},
               {"b_vertices", B.num_vertices()},
               {"b_faces", B.num_faces()},
               {"a_self_intersections", si_a},
               {"b_self_intersections", si_b},
               {"deformation",
                {{"description",
                  "p -> p + amplitude sin(omega k.p + phase) d (d perpendicular to k), applied for each wave in "
                  "order; amplitude = deform * extent, omega = 2 pi / extent, extent = A's bounding-box diagonal"},
                 {"deform", args.deform},
                 {"extent", extent},
                 {"waves", {waves[0].to_json(), waves[1].to_json()}}}},
               {"rigid",
                {{"description", "p -> R (p - centre) + centre + translation, after the deformation"},
                 {"rotate_deg", args.rotate_deg},
                 {"axis", {axis.x(), axis.y(), axis.z()}},
                 {"R", {{R(0, 0), R(0, 1), R(0, 2)}, {R(1, 0), R(1, 1), R(1, 2)}, {R(2, 0), R(2, 1), R(2, 2)}}},
                 {"centre", {centre.x(), centre.y(), centre.z()}},
                 {"translation", {shift.x(), shift.y(), shift.z()}}}},
               {"truth_info", truth_info}};
  if (!args.json_out.empty()) write_json_atomically(args.json_out, info);
  std::cout << "make-truth: " << args.a << " (" << nA << " V) -> " << args.b_out << " (" << B.num_vertices() << " V, "
            << B.num_faces() << " F, remesh " << args.remesh << ", rotate " << args.rotate_deg << " deg, deform "
            << args.deform << "), truth " << args.truth << " (" << nA << " rows)";
  if (truth_info.contains("closest_distance_max_over_sqrt_area"))
    std::cout << ", closest-point distance mean " << fmt("%.3g", truth_info["closest_distance_mean_over_sqrt_area"])
              << " max " << fmt("%.3g", truth_info["closest_distance_max_over_sqrt_area"]) << " (/sqrt(area B))";
  std::cout << "\n";
  return kOk;
}

// ---------------------------------------------------------------------------------------------
// make-truth-closest

/// Area-weighted second moment of the surface about the origin: sum over faces of area/12 *
/// (sum_i v_i v_i^T + S S^T), S = v_0 + v_1 + v_2 (exact for a triangle's uniform density).
Eigen::Matrix3d second_moment(const TriMesh& m) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  const Eigen::VectorXd a = sm::face_areas(m.V, m.F);
  for (int f = 0; f < m.num_faces(); ++f) {
    Vector3d s = Vector3d::Zero();
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const Vector3d v = m.V.row(m.F(f, k)).transpose();
      s += v;
      sum += v * v.transpose();
    }
    C += a(f) / 12 * (sum + s * s.transpose());
  }
  return C;
}

/// Centred on the area centroid and scaled by 1/sqrt(area); with pca also rotated onto the
/// principal axes (descending moments; each axis signed so that the third moment of the face
/// centroids along it is positive; the last axis completing a right-handed frame).
Points normalise_frame(const TriMesh& m, bool pca) {
  const Vector3d c = sm::surface_centroid(m);
  const double s = std::sqrt(total_area(m));
  TriMesh n = m;
  for (int i = 0; i < n.num_vertices(); ++i) n.V.row(i) = (m.V.row(i) - c.transpose()) / s;
  if (!pca) return n.V;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(second_moment(n));
  Eigen::Matrix3d E;
  for (int k = 0; k < 3; ++k) E.col(k) = es.eigenvectors().col(2 - k);  // descending
  const Eigen::VectorXd a = sm::face_areas(n.V, n.F);
  for (int k = 0; k < 2; ++k) {
    double skew = 0;
    for (int f = 0; f < n.num_faces(); ++f) {
      const Vector3d g = (n.V.row(n.F(f, 0)) + n.V.row(n.F(f, 1)) + n.V.row(n.F(f, 2))).transpose() / 3;
      skew += a(f) * std::pow(g.dot(E.col(k)), 3);
    }
    if (skew < 0) E.col(k) = -E.col(k);
  }
  E.col(2) = E.col(0).cross(E.col(1));
  return n.V * E;  // row p -> (E^T p)^T
}

struct ClosestArgs {
  std::string a, b, truth, json_out, align = "none";
};

int cmd_make_truth_closest(const ClosestArgs& args) {
  if (args.align != "none" && args.align != "pca") throw UsageError("--align expects none or pca, got '" + args.align + "'");
  for (const std::string& o : {args.truth, args.json_out})
    if (!o.empty() && ((!sm::is_generated_spec(args.a) && same_file(o, args.a)) ||
                       (!sm::is_generated_spec(args.b) && same_file(o, args.b))))
      throw UsageError("refusing to overwrite an input with an output");
  if (!args.json_out.empty() && same_file(args.json_out, args.truth)) throw UsageError("the outputs must be different files");
  try {
    check_output_file(args.truth);
    if (!args.json_out.empty()) check_output_file(args.json_out);
  } catch (const sm::IOError& e) {
    std::cerr << "sm_correspondence: " << e.what() << "\n";
    return kBadOutput;
  }
  const sm::LoadedMesh la = load_checked(args.a), lb = load_checked(args.b);
  const bool pca = args.align == "pca";
  const TriMesh An{normalise_frame(la.mesh, pca), la.mesh.F};
  const TriMesh Bn{normalise_frame(lb.mesh, pca), lb.mesh.F};
  const ClosestPoint cp(Bn);
  std::vector<BaryPoint> truth(An.num_vertices());
  std::vector<double> dist(An.num_vertices());
  for (int i = 0; i < An.num_vertices(); ++i) truth[i] = cp.query(An.V.row(i).transpose(), &dist[i]);  // B's area is 1 here
  write_bary_csv(args.truth, truth);
  const double mean = std::accumulate(dist.begin(), dist.end(), 0.0) / dist.size();
  const double mx = *std::max_element(dist.begin(), dist.end());
  if (!args.json_out.empty())
    write_json_atomically(args.json_out, {{"command", "make-truth-closest"},
                                          {"a", args.a},
                                          {"b", args.b},
                                          {"truth", args.truth},
                                          {"align", args.align},
                                          {"closest_distance_mean_over_sqrt_area", mean},
                                          {"closest_distance_max_over_sqrt_area", mx}});
  std::cout << "make-truth-closest: " << An.num_vertices() << " vertices of " << args.a << " onto " << args.b
            << " (align " << args.align << "): closest-point distance mean " << fmt("%.4g", mean) << " max "
            << fmt("%.4g", mx) << " (frames normalised to area 1) -> " << args.truth << "\n";
  return kOk;
}

// ---------------------------------------------------------------------------------------------
// error

struct Summary {
  long n = 0;
  double mean = NAN, median = NAN, p90 = NAN, max = NAN, rms = NAN;
  json to_json() const {
    return {{"count", n}, {"mean", mean}, {"median", median}, {"p90", p90}, {"max", max}, {"rms", rms}};
  }
  std::string line() const {
    return "mean " + fmt("%.4g", mean) + " median " + fmt("%.4g", median) + " p90 " + fmt("%.4g", p90) + " max " +
           fmt("%.4g", max);
  }
};

/// Linear interpolation between order statistics (numpy's default percentile).
double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return NAN;
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(sorted.size() - 1, lo + 1);
  return sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

Summary summarise(std::vector<double> x) {
  Summary s;
  s.n = static_cast<long>(x.size());
  if (x.empty()) return s;
  std::sort(x.begin(), x.end());
  double sum = 0, sq = 0;
  for (double v : x) sum += v, sq += v * v;
  s.mean = sum / x.size();
  s.rms = std::sqrt(sq / x.size());
  s.median = percentile(x, 0.5);
  s.p90 = percentile(x, 0.9);
  s.max = x.back();
  return s;
}

struct ErrorArgs {
  std::string a, b, truth, morph, map, landmarks, json_out;
};

int cmd_error(const ErrorArgs& args) {
  if (args.morph.empty() == args.map.empty()) throw UsageError("error needs exactly one of --morph DIR and --map FILE");
  if (!args.json_out.empty()) {
    for (const std::string& in : {args.a, args.b, args.truth, args.map, args.landmarks})
      if (!in.empty() && !sm::is_generated_spec(in) && same_file(args.json_out, in))
        throw UsageError("refusing to overwrite the input " + in + " with --json");
    if (!args.morph.empty() && same_file(args.json_out, (fs::path(args.morph) / "merged_b.obj").string()))
      throw UsageError("refusing to overwrite the morph's merged_b.obj with --json");
    try {
      check_output_file(args.json_out);
    } catch (const sm::IOError& e) {
      std::cerr << "sm_correspondence: " << e.what() << "\n";
      return kBadOutput;
    }
  }
  const sm::LoadedMesh la = load_checked(args.a), lb = load_checked(args.b);
  const TriMesh& B = lb.mesh;
  const int nA = la.mesh.num_vertices(), nB = B.num_vertices();
  const double area_b = total_area(B), scale = std::sqrt(area_b);
  const auto truth = read_bary_csv(args.truth, nA, B.num_faces());

  // where the morph sends A's vertices on B
  Points mapped(nA, 3);
  std::string source;
  if (!args.morph.empty()) {
    source = (fs::path(args.morph) / "merged_b.obj").string();
    const TriMesh mb = read_plain(source);
    if (mb.num_vertices() < nA + nB)
      throw sm::InputError(source + ": " + std::to_string(mb.num_vertices()) +
                           " vertices, fewer than A's and B's together (" + std::to_string(nA) + " + " +
                           std::to_string(nB) + "); is it the morph of these meshes?");
    // the merged mesh holds B's vertices (at their positions on B) after A's: a check that B is the morph's B
    double worst = 0;
    for (int j = 0; j < nB; ++j) worst = std::max(worst, (mb.V.row(nA + j) - B.V.row(j)).norm());
    if (worst > 1e-6 * scale)
      throw sm::InputError(source + ": its vertices " + std::to_string(nA) + ".." + std::to_string(nA + nB - 1) +
                           " are not B's vertices (off by up to " + fmt("%.3g", worst / scale) +
                           " sqrt(area B)); is it the morph of " + args.a + " into " + args.b + "?");
    mapped = mb.V.topRows(nA);
  } else {
    source = args.map;
    const auto m = read_bary_csv(args.map, nA, B.num_faces());
    for (int i = 0; i < nA; ++i) mapped.row(i) = position(B, m[i]).transpose();
  }

  std::vector<double> err(nA);
  for (int i = 0; i < nA; ++i) err[i] = (mapped.row(i).transpose() - position(B, truth[i])).norm() / scale;
  const Summary all = summarise(err);
  json out = {{"command", "error"},
              {"a", args.a},
              {"b", args.b},
              {"truth", args.truth},
              {args.morph.empty() ? "map" : "morph", args.morph.empty() ? args.map : args.morph},
              {"a_vertices", nA},
              {"b_vertices", nB},
              {"b_area", area_b},
              {"normalisation", "Euclidean distance on B between the mapped and the true position / sqrt(area of B)"},
              {"error", all.to_json()}};
  std::string line = "error (/sqrt(area B)) over " + std::to_string(nA) + " vertices: " + all.line();
  if (!args.landmarks.empty()) {
    const auto lm = read_landmarks(args.landmarks, nA, nB);
    std::vector<double> le;
    for (const auto& [a, b] : lm) le.push_back((mapped.row(a) - B.V.row(b)).norm() / scale);
    const Summary ls = summarise(le);
    out["landmarks"] = ls.to_json();
    out["landmarks"]["file"] = args.landmarks;
    line += "; " + std::to_string(lm.size()) + " landmarks: " + ls.line();
  }
  if (!args.json_out.empty()) write_json_atomically(args.json_out, out);
  std::cout << line << "\n";
  return kOk;
}

// ---------------------------------------------------------------------------------------------
// quality

struct QualityArgs {
  std::string morph, t = "0.25,0.5,0.75", json_out;
  double sliver = 1e-6;
};

int cmd_quality(const QualityArgs& args) {
  std::vector<double> ts;
  {
    std::stringstream ss(args.t);
    for (std::string x; std::getline(ss, x, ',');) ts.push_back(sm::parse_number_arg("--t", trim(x), 0, 1));
    if (ts.empty() || (!args.t.empty() && args.t.back() == ','))
      throw UsageError("--t expects a comma-separated list of numbers in [0, 1], got '" + args.t + "'");
  }
  const std::string pa = (fs::path(args.morph) / "merged_a.obj").string();
  const std::string pb = (fs::path(args.morph) / "merged_b.obj").string();
  if (!args.json_out.empty()) {
    if (same_file(args.json_out, pa) || same_file(args.json_out, pb))
      throw UsageError("refusing to overwrite the morph's merged meshes with --json");
    try {
      check_output_file(args.json_out);
    } catch (const sm::IOError& e) {
      std::cerr << "sm_correspondence: " << e.what() << "\n";
      return kBadOutput;
    }
  }
  const TriMesh ma = read_plain(pa), mb = read_plain(pb);
  if (ma.num_vertices() != mb.num_vertices())
    throw sm::InputError(pb + ": " + std::to_string(mb.num_vertices()) + " vertices, but " + pa + " has " +
                         std::to_string(ma.num_vertices()) + " (not the two ends of one morph)");
  if (ma.num_faces() != mb.num_faces() || ma.F != mb.F)
    throw sm::InputError(pb + ": its faces are not those of " + pa + " (not the two ends of one morph)");
  const Faces& F = ma.F;
  const int nf = ma.num_faces();

  SurfaceMesh smesh = to_surface_mesh(ma, pa);
  const auto set_positions = [&](const Points& V) {
    for (int v = 0; v < V.rows(); ++v)
      smesh.point(SurfaceMesh::Vertex_index(static_cast<SurfaceMesh::size_type>(v))) = Point3(V(v, 0), V(v, 1), V(v, 2));
  };
  const auto normals = [&](const Points& V) {
    Points N(nf, 3);
    for (int f = 0; f < nf; ++f) {
      const Vector3d a = V.row(F(f, 0)).transpose(), b = V.row(F(f, 1)).transpose(), c = V.row(F(f, 2)).transpose();
      N.row(f) = (b - a).cross(c - a).transpose();  // length = 2 area
    }
    return N;
  };
  const Points N0 = normals(ma.V), N1 = normals(mb.V);
  const Eigen::VectorXd A0 = 0.5 * N0.rowwise().norm(), A1 = 0.5 * N1.rowwise().norm();
  const double area0 = A0.sum(), area1 = A1.sum();

  // a sliver: a face whose area is below args.sliver times the mean face area of its mesh
  const auto slivers = [&](const Eigen::VectorXd& a) {
    const double lim = args.sliver * a.sum() / std::max(1, nf);
    std::vector<char> s(nf);
    for (int f = 0; f < nf; ++f) s[f] = a(f) < lim;
    return s;
  };
  const std::vector<char> sl0 = slivers(A0), sl1 = slivers(A1);
  const auto count = [](const std::vector<char>& s) { return static_cast<long>(std::count(s.begin(), s.end(), 1)); };
  set_positions(ma.V);
  const SelfIntersections si0 = count_self_intersections(smesh, F, &sl0);
  set_positions(mb.V);
  const SelfIntersections si1 = count_self_intersections(smesh, F, &sl1);

  json per_t = json::array();
  std::string line = "quality of " + args.morph + " (" + std::to_string(ma.num_vertices()) + " V, " +
                     std::to_string(nf) + " F): self-intersecting pairs (without slivers) t=0: " +
                     std::to_string(si0.intersecting) + " (" + std::to_string(si0.intersecting_without_slivers) +
                     "), t=1: " + std::to_string(si1.intersecting) + " (" +
                     std::to_string(si1.intersecting_without_slivers) + ")";
  for (double t : ts) {
    const Points Vt = (1 - t) * ma.V + t * mb.V;
    set_positions(Vt);
    const Points Nt = normals(Vt);
    const Eigen::VectorXd At = 0.5 * Nt.rowwise().norm();
    const std::vector<char> slt = slivers(At);
    const SelfIntersections si = count_self_intersections(smesh, F, &slt);
    long flips = 0, flips_ns = 0, skipped = 0;
    double flipped_area = 0;
    std::vector<double> ratio;
    ratio.reserve(nf);
    double area_t = 0;
    for (int f = 0; f < nf; ++f) {
      const double at = At(f);
      if (Nt.row(f).dot(N0.row(f)) < 0 && Nt.row(f).dot(N1.row(f)) < 0) {
        ++flips;
        flipped_area += at;
        if (!slt[f] && !sl0[f] && !sl1[f]) ++flips_ns;
      }
      area_t += at;
      const double ends = 0.5 * (A0(f) + A1(f));
      if (ends > 0) ratio.push_back(at / ends);
      else ++skipped;
    }
    std::sort(ratio.begin(), ratio.end());
    const double total_ratio = area_t / (0.5 * (area0 + area1));
    json r = {{"t", t},
              {"self_intersections", si.to_json()},
              {"flipped_faces", flips},
              {"flipped_faces_without_slivers", flips_ns},
              {"flipped_area_fraction", area_t > 0 ? flipped_area / area_t : NAN},
              {"sliver_faces", count(slt)},
              {"area", area_t},
              {"area_ratio", total_ratio},
              {"face_area_ratio",
               {{"min", ratio.empty() ? NAN : ratio.front()},
                {"p01", percentile(ratio, 0.01)},
                {"median", percentile(ratio, 0.5)},
                {"p99", percentile(ratio, 0.99)},
                {"max", ratio.empty() ? NAN : ratio.back()},
                {"faces_with_zero_end_areas", skipped}}}};
    per_t.push_back(r);
    line += "; t=" + fmt("%g", t) + ": " + std::to_string(si.intersecting) + " pairs (" +
            std::to_string(si.intersecting_without_slivers) + " without slivers), " + std::to_string(flips) + " flips (" +
            std::to_string(flips_ns) + "), area ratio " + fmt("%.4f", total_ratio) + " (faces " +
            fmt("%.3g", ratio.empty() ? NAN : ratio.front()) + ".." + fmt("%.3g", ratio.empty() ? NAN : ratio.back()) + ")";
  }
  const json out = {
      {"command", "quality"},
      {"morph", args.morph},
      {"vertices", ma.num_vertices()},
      {"faces", nf},
      {"sliver_threshold", args.sliver},
      {"definitions",
       {{"intermediate", "(1 - t) merged_a + t merged_b"},
        {"intersecting_pairs", "face pairs sharing no vertex whose triangles intersect (exact predicates)"},
        {"adjacent_overlaps", "face pairs sharing a vertex or an edge that intersect beyond it"},
        {"degenerate_faces", "faces with exactly collinear corners (not tested against others)"},
        {"sliver", "a face whose area is below sliver_threshold times the mean face area of its mesh (at that t)"},
        {"intersecting_pairs_without_slivers", "intersecting pairs of which neither face is a sliver at that t"},
        {"flipped_faces", "faces whose normal has a negative dot product with both its t=0 and its t=1 normal"},
        {"flipped_faces_without_slivers", "flipped faces that are slivers neither at t nor at either end"},
        {"flipped_area_fraction", "area at t of the flipped faces / total area at t"},
        {"area_ratio", "total area at t / mean of the two ends' total areas"},
        {"face_area_ratio", "per face: area at t / mean of its two end areas (faces with both ends 0 left out)"}}},
      {"ends",
       {{"t0", {{"area", area0}, {"sliver_faces", count(sl0)}, {"self_intersections", si0.to_json()}}},
        {"t1", {{"area", area1}, {"sliver_faces", count(sl1)}, {"self_intersections", si1.to_json()}}}}},
      {"per_t", per_t}};
  if (!args.json_out.empty()) write_json_atomically(args.json_out, out);
  std::cout << line << "\n";
  return kOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "sm_correspondence: ground-truth correspondences, the error of a morph's correspondence against them, "
      "and the quality of a morph's intermediate shapes.\n"
      "Exit: 0 done, 1 usage, 2 bad input (message names the file and line), 4 output not writable."};
  app.require_subcommand(1);

  MakeTruthArgs mt;
  auto* c_mt = app.add_subcommand(
      "make-truth",
      "B_OUT = a moved, deformed, re-meshed copy of A and TRUTH.csv = where every vertex of A lies on B.\n"
      "Deformation: two seeded shear waves p -> p + AMP*extent*sin(2 pi k.p/extent + phase) d (unit k, unit d "
      "perpendicular to k, extent = A's bounding-box diagonal): each is a bijection of space with Jacobian "
      "determinant 1, so B stays closed, genus 0 and free of self-intersection (checked; refused otherwise). "
      "Then a rotation by DEG about a seeded axis through A's bounding-box centre and a translation by FRAC*extent.\n"
      "--remesh none: A's faces, vertices and faces in a seeded shuffled order; subdivide: one midpoint 1-to-4 "
      "subdivision (before the deformation), shuffled; decimate:N: the deformed A decimated to about N vertices "
      "(core/decimate.hpp), shuffled. Truth: exact (a vertex of B) for none and subdivide; for decimate the "
      "closest point of A's deformed vertex on the decimated deformed surface, in the deformed frame before the "
      "rigid motion (which keeps faces and barycentric coordinates).");
  c_mt->add_option("A", mt.a, "mesh file or gen: spec")->required();
  c_mt->add_option("-o", mt.b_out, "B to write (.obj, .off, .ply)")->required();
  c_mt->add_option("--truth", mt.truth, "TRUTH.csv to write (vertex,face,u,v,w)")->required();
  c_mt->add_option("--seed", mt.seed, "seed of the axis, shift, waves and shuffles")->capture_default_str();
  c_mt->add_option("--rotate", mt.rotate_deg, "rotation in degrees")->capture_default_str()->check(CLI::Range(-360.0, 360.0));
  c_mt->add_option("--translate", mt.translate, "translation, fraction of A's extent")->capture_default_str()->check(CLI::Range(0.0, 100.0));
  c_mt->add_option("--deform", mt.deform, "wave amplitude AMP, fraction of A's extent (0: none)")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  c_mt->add_option("--remesh", mt.remesh, "none | subdivide | decimate:N")->capture_default_str();
  c_mt->add_option("--json", mt.json_out, "also write the parameters (rotation, waves, ...) as JSON");

  ClosestArgs ct;
  auto* c_ct = app.add_subcommand(
      "make-truth-closest",
      "TRUTH.csv for A onto an existing B: every vertex of A to its closest point on B, after centring both on "
      "their area centroid and scaling by 1/sqrt(area); --align pca also rotates both onto their principal axes "
      "(signed by the third moment; unreliable for near-symmetric shapes), none (default) assumes the meshes share "
      "a frame up to centre and scale.");
  c_ct->add_option("A", ct.a, "mesh file or gen: spec")->required();
  c_ct->add_option("B", ct.b, "mesh file or gen: spec")->required();
  c_ct->add_option("--truth", ct.truth, "TRUTH.csv to write")->required();
  c_ct->add_option("--align", ct.align, "none | pca")->capture_default_str();
  c_ct->add_option("--json", ct.json_out, "also write a summary as JSON");

  ErrorArgs er;
  auto* c_er = app.add_subcommand(
      "error",
      "Correspondence error of a morph: per vertex of A, the distance between where the morph puts it on B "
      "(vertex i < |V_A| of DIR/merged_b.obj, or the --map file's face and barycentrics) and its truth position, "
      "divided by sqrt(area of B); mean, median, 90th percentile, max (and the same over --landmarks, whose truth "
      "is the B vertex named).");
  c_er->add_option("A", er.a, "the morph's first mesh")->required();
  c_er->add_option("B", er.b, "the morph's second mesh")->required();
  c_er->add_option("--truth", er.truth, "TRUTH.csv (vertex,face,u,v,w)")->required();
  c_er->add_option("--morph", er.morph, "a `spheremorph morph` output directory (reads merged_b.obj)");
  c_er->add_option("--map", er.map, "A's vertices on B as vertex,face,u,v,w (instead of --morph)");
  c_er->add_option("--landmarks", er.landmarks, "lines 'vertex_of_A vertex_of_B', # comments");
  c_er->add_option("--json", er.json_out, "write the numbers as JSON");

  QualityArgs qu;
  auto* c_qu = app.add_subcommand(
      "quality",
      "Morph quality: for each t the intermediate (1-t) merged_a + t merged_b: self-intersecting face pairs (exact; "
      "pairs sharing no vertex, with folds of adjacent faces and degenerate faces counted apart), faces whose "
      "normal opposes both ends' normals, total area / mean of the ends' areas, per-face area ratios; and the "
      "self-intersections of the ends.");
  c_qu->add_option("--morph", qu.morph, "a `spheremorph morph` output directory")->required();
  c_qu->add_option("--t", qu.t, "comma-separated t values in [0, 1]")->capture_default_str();
  c_qu->add_option("--sliver", qu.sliver,
                   "a face with less than this times the mean face area is a sliver (counted apart; the merged "
                   "mesh has many, whose normals and exact intersections are rounding noise)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  c_qu->add_option("--json", qu.json_out, "write the numbers as JSON");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kOk : kUsage;
  }
  try {
    if (c_mt->parsed()) return cmd_make_truth(mt);
    if (c_ct->parsed()) return cmd_make_truth_closest(ct);
    if (c_er->parsed()) return cmd_error(er);
    if (c_qu->parsed()) return cmd_quality(qu);
  } catch (const UsageError& e) {
    std::cerr << "sm_correspondence: " << e.what() << "\n";
    return kUsage;
  } catch (const std::invalid_argument& e) {  // parse_number_arg / parse_integer_arg
    std::cerr << "sm_correspondence: " << e.what() << "\n";
    return kUsage;
  } catch (const sm::InputError& e) {
    std::cerr << "sm_correspondence: " << e.what() << "\n";
    return kBadInput;
  } catch (const sm::IOError& e) {
    std::cerr << "sm_correspondence: " << e.what() << "\n";
    return kBadOutput;
  } catch (const std::exception& e) {
    std::cerr << "sm_correspondence: " << e.what() << "\n";
    return kBadInput;
  }
  return kUsage;
}
