#include "topology.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <numeric>
#include <queue>
#include <unordered_set>

#include "errors.hpp"

namespace sm {
namespace {

struct UnionFind {
  std::vector<int> p;
  explicit UnionFind(int n) : p(n) { std::iota(p.begin(), p.end(), 0); }
  int find(int x) {
    while (p[x] != x) x = p[x] = p[p[x]];
    return x;
  }
  void unite(int a, int b) { p[find(a)] = find(b); }
};

// One entry per face corner edge: undirected key (lo, hi), the face, and whether the face
// traverses it lo -> hi.
struct EdgeUse {
  int lo, hi, face;
  bool forward;
  bool operator<(const EdgeUse& o) const { return lo != o.lo ? lo < o.lo : hi != o.hi ? hi < o.hi : face < o.face; }
};

std::vector<EdgeUse> edge_uses(const Faces& F) {
  std::vector<EdgeUse> uses;
  uses.reserve(static_cast<size_t>(F.rows()) * 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a == b) continue;
      uses.push_back({std::min(a, b), std::max(a, b), static_cast<int>(f), a < b});
    }
  std::sort(uses.begin(), uses.end());
  return uses;
}

std::string edge_name(int a, int b) { return std::to_string(a) + "-" + std::to_string(b); }

// Per face, whether to flip it so that every interior edge is traversed in opposite directions by
// its two faces (breadth-first from one seed face per component). *conflict is set when no such
// choice exists: the surface is not orientable (a Moebius strip, Klein bottle, projective plane).
std::vector<signed char> orientation_flips(const Faces& F, bool* conflict) {
  const int nf = static_cast<int>(F.rows());
  const auto uses = edge_uses(F);
  // Face adjacency across every edge with exactly two faces; "same" means both traverse the edge
  // in the same direction (then one of them must be flipped).
  std::vector<std::vector<std::pair<int, bool>>> adj(nf);
  for (size_t i = 0; i + 1 < uses.size(); ++i)
    if (uses[i].lo == uses[i + 1].lo && uses[i].hi == uses[i + 1].hi &&
        (i + 2 >= uses.size() || uses[i + 2].lo != uses[i].lo || uses[i + 2].hi != uses[i].hi) &&
        (i == 0 || uses[i - 1].lo != uses[i].lo || uses[i - 1].hi != uses[i].hi)) {
      bool same = uses[i].forward == uses[i + 1].forward;
      adj[uses[i].face].push_back({uses[i + 1].face, same});
      adj[uses[i + 1].face].push_back({uses[i].face, same});
    }
  std::vector<signed char> flip(nf, -1);
  bool bad = false;
  for (int seed = 0; seed < nf; ++seed) {
    if (flip[seed] >= 0) continue;
    flip[seed] = 0;
    std::queue<int> q;
    q.push(seed);
    while (!q.empty()) {
      int f = q.front();
      q.pop();
      for (auto [g, same] : adj[f]) {
        signed char want = static_cast<signed char>(flip[f] ^ (same ? 1 : 0));
        if (flip[g] < 0) {
          flip[g] = want;
          q.push(g);
        } else if (flip[g] != want) {
          bad = true;
        }
      }
    }
  }
  if (conflict) *conflict = bad;
  return flip;
}

}  // namespace

double signed_volume(const TriMesh& m) {
  if (m.V.rows() == 0) return 0;
  // About the bounding box's centre: a.(b x c) of coordinates far from the origin (a unit
  // sphere offset by 1e10) cancels to rounding noise, and its sign would decide the orientation.
  const Eigen::RowVector3d o = 0.5 * (m.V.colwise().minCoeff() + m.V.colwise().maxCoeff());
  double vol = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = (m.V.row(m.F(f, 0)) - o).transpose(), b = (m.V.row(m.F(f, 1)) - o).transpose(),
                          c = (m.V.row(m.F(f, 2)) - o).transpose();
    vol += a.dot(b.cross(c));
  }
  return vol / 6.0;
}

TopologyReport analyse_topology(const TriMesh& mesh) {
  TopologyReport r;
  const int n = mesh.num_vertices();
  const int nf = mesh.num_faces();
  r.vertices = n;
  r.faces = nf;

  std::string first_degenerate, first_duplicate;
  struct TripleHash {
    size_t operator()(const std::array<int, 3>& t) const {
      return std::hash<unsigned long long>()((static_cast<unsigned long long>(t[0]) * 0x9E3779B97F4A7C15ull) ^
                                             (static_cast<unsigned long long>(t[1]) << 21) ^
                                             (static_cast<unsigned long long>(t[2]) << 42));
    }
  };
  std::unordered_set<std::array<int, 3>, TripleHash> seen;  // sorted vertex triples, compared exactly
  std::vector<char> used(n, 0);
  for (int f = 0; f < nf; ++f) {
    int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    used[a] = used[b] = used[c] = 1;
    if (a == b || b == c || a == c) {
      if (r.degenerate_faces++ == 0) first_degenerate = std::to_string(f);
      continue;
    }
    std::array<int, 3> s{a, b, c};
    std::sort(s.begin(), s.end());
    if (!seen.insert(s).second && r.duplicate_faces++ == 0) first_duplicate = std::to_string(f);
  }
  std::string first_unused;
  for (int v = 0; v < n; ++v)
    if (!used[v] && r.unused_vertices++ == 0) first_unused = std::to_string(v);

  const auto uses = edge_uses(mesh.F);
  std::string first_boundary, first_nonmanifold;
  UnionFind comp(n);
  for (int f = 0; f < nf; ++f) {
    comp.unite(mesh.F(f, 0), mesh.F(f, 1));
    comp.unite(mesh.F(f, 1), mesh.F(f, 2));
  }
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    while (j < uses.size() && uses[j].lo == uses[i].lo && uses[j].hi == uses[i].hi) ++j;
    const size_t count = j - i;
    r.edges++;
    if (count == 1 && r.boundary_edges++ == 0) first_boundary = edge_name(uses[i].lo, uses[i].hi);
    if (count > 2 && r.nonmanifold_edges++ == 0) first_nonmanifold = edge_name(uses[i].lo, uses[i].hi);
    if (count == 2 && uses[i].forward == uses[i + 1].forward) r.inconsistent_edges++;
    i = j;
  }

  // Non-manifold vertices: the faces around a vertex, joined across the edges at that vertex,
  // must form a single fan.
  std::string first_nm_vertex;
  {
    const VertexFaces vf = vertex_faces(mesh.F, n);
    std::vector<std::pair<int, int>> spokes;  // (other vertex, local face index)
    for (int v = 0; v < n; ++v) {
      const int b = vf.ptr[v], e = vf.ptr[v + 1];
      if (e - b == 0) continue;
      spokes.clear();
      for (int k = b; k < e; ++k) {
        int f = vf.idx[k];
        for (int c = 0; c < 3; ++c)
          if (mesh.F(f, c) != v) spokes.push_back({mesh.F(f, c), k - b});
      }
      std::sort(spokes.begin(), spokes.end());
      UnionFind fan(e - b);
      for (size_t s = 1; s < spokes.size(); ++s)
        if (spokes[s].first == spokes[s - 1].first) fan.unite(spokes[s].second, spokes[s - 1].second);
      int fans = 0;
      for (int k = 0; k < e - b; ++k)
        if (fan.find(k) == k) ++fans;
      if (fans > 1 && r.nonmanifold_vertices++ == 0) first_nm_vertex = std::to_string(v);
    }
  }

  for (int v = 0; v < n; ++v)  // unused vertices are reported as such, not as components
    if (used[v] && comp.find(v) == v) r.components++;
  r.euler_characteristic = n - r.edges + nf;

  auto& P = r.problems;
  if (r.degenerate_faces) P.push_back(std::to_string(r.degenerate_faces) + " face(s) repeat a vertex index (first: face " + first_degenerate + ")");
  if (r.duplicate_faces) P.push_back(std::to_string(r.duplicate_faces) + " duplicate face(s) (first: face " + first_duplicate + ")");
  if (r.unused_vertices) P.push_back(std::to_string(r.unused_vertices) + " vertex(es) used by no face (first: vertex " + first_unused + "); remove them, the output keeps the input's vertex order");
  if (r.boundary_edges) P.push_back(std::to_string(r.boundary_edges) + " boundary edge(s): the mesh is not closed (first: edge " + first_boundary + ")");
  if (r.nonmanifold_edges) P.push_back(std::to_string(r.nonmanifold_edges) + " non-manifold edge(s) with more than two faces (first: edge " + first_nonmanifold + ")");
  if (r.nonmanifold_vertices) P.push_back(std::to_string(r.nonmanifold_vertices) + " non-manifold vertex(es) whose faces form several fans (first: vertex " + first_nm_vertex + ")");
  if (r.components != 1) P.push_back(std::to_string(r.components) + " connected components (exactly one is needed)");
  // (unused vertices would shift V - E + F: no genus is claimed for such a mesh)
  const bool closed_manifold = !r.degenerate_faces && !r.duplicate_faces && !r.boundary_edges &&
                               !r.nonmanifold_edges && !r.nonmanifold_vertices && r.components == 1 &&
                               !r.unused_vertices;
  // Orientability is a question for every closed manifold component (unused vertices or several
  // components do not change it).
  if (!r.degenerate_faces && !r.duplicate_faces && !r.boundary_edges && !r.nonmanifold_edges && !r.nonmanifold_vertices) {
    bool non_orientable = false;
    orientation_flips(mesh.F, &non_orientable);
    r.orientable = !non_orientable;
    if (non_orientable)
      P.push_back("not orientable: no consistent orientation of the faces exists, as on a Klein bottle or a projective "
                  "plane; only an orientable genus-0 surface can be mapped to the sphere");
  }
  if (closed_manifold && r.orientable) {
    r.genus = (2 - r.euler_characteristic) / 2;
    if (r.euler_characteristic != 2)
      P.push_back("genus " + std::to_string(r.genus) + " (Euler characteristic " + std::to_string(r.euler_characteristic) + "); only genus 0 can be mapped to the sphere");
  }
  r.accepted = P.empty();
  if (r.accepted) r.outward = r.inconsistent_edges == 0 && signed_volume(mesh) >= 0;
  return r;
}

int orient_outward(TriMesh& mesh) {
  const int nf = mesh.num_faces();
  if (nf == 0) return 0;
  std::vector<signed char> flip = orientation_flips(mesh.F, nullptr);
  int flipped = 0;
  for (int f = 0; f < nf; ++f)
    if (flip[f]) std::swap(mesh.F(f, 1), mesh.F(f, 2));
  if (signed_volume(mesh) < 0) {
    for (int f = 0; f < nf; ++f) std::swap(mesh.F(f, 1), mesh.F(f, 2));
    for (int f = 0; f < nf; ++f) flip[f] ^= 1;
  }
  for (int f = 0; f < nf; ++f) flipped += flip[f];
  return flipped;
}

void check_mesh_or_throw(TriMesh& mesh, const std::string& name, TopologyReport* report, int* reoriented) {
  TopologyReport r = analyse_topology(mesh);
  if (!r.accepted) {
    std::string msg = name + ": not a closed, manifold, connected genus-0 triangle mesh:";
    for (const auto& p : r.problems) msg += "\n  - " + p;
    if (report) *report = r;
    throw InputError(msg);
  }
  int flipped = orient_outward(mesh);
  if (reoriented) *reoriented = flipped;
  if (report) *report = r;
}

LoadedMesh load_and_check_mesh(const std::string& path) {
  LoadedMesh lm;
  lm.mesh = read_mesh(path, &lm.read, &lm.attributes);
  const Faces before = lm.mesh.F;
  check_mesh_or_throw(lm.mesh, path, &lm.topology, &lm.reoriented_faces);
  if (lm.attributes.has_uv() && lm.reoriented_faces > 0)  // a flipped face swapped corners 1 and 2: so do its coordinates
    for (Eigen::Index f = 0; f < before.rows(); ++f)
      if (lm.mesh.F(f, 1) != before(f, 1)) std::swap(lm.attributes.uv_faces(f, 1), lm.attributes.uv_faces(f, 2));
  return lm;
}

}  // namespace sm
