#include "regions.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <unordered_map>
#include <unordered_set>

namespace sm::features {
namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
};

// One sweep of the vertices in `order` (ascending h): the 0-dimensional persistence of the sublevel
// sets of h on the vertex graph, with neighbours across a blocked pair ignored. At a vertex joining
// several components the oldest (lowest birth; earliest in order on ties) survives; a younger one
// is merged into it when its persistence h(v) - h(birth) is below merge_below (infinity: always,
// the standard elder rule), else it stays a component of its own and v joins the oldest.
struct Sweep {
  std::vector<int> label;        // per vertex: the birth vertex of its component at the end
  std::vector<double> persistence;  // per vertex that gave birth: its persistence (inf: alive)
  int births = 0, merges = 0;
};

template <class Blocked>
Sweep sweep(const std::vector<int>& order, const std::vector<int>& pos, const Eigen::VectorXd& h,
            const VertexFaces& nbrs, Blocked blocked, double merge_below) {
  const int n = static_cast<int>(order.size());
  UnionFind uf(n);
  std::vector<char> done(n, 0);
  std::vector<int> birth(n, -1);  // per root: its birth vertex
  Sweep s;
  s.persistence.assign(n, -1);
  std::vector<int> roots;
  for (int v : order) {
    roots.clear();
    for (int k = nbrs.ptr[v]; k < nbrs.ptr[v + 1]; ++k) {
      const int u = nbrs.idx[k];
      if (!done[u] || blocked(u, v)) continue;
      const int r = uf.find(u);
      if (std::find(roots.begin(), roots.end(), r) == roots.end()) roots.push_back(r);
    }
    done[v] = 1;
    if (roots.empty()) {
      birth[v] = v;
      s.persistence[v] = std::numeric_limits<double>::infinity();
      ++s.births;
      continue;
    }
    // pos[] follows h, so the earliest birth in the sweep is the oldest component
    std::sort(roots.begin(), roots.end(), [&](int a, int b) { return pos[birth[a]] < pos[birth[b]]; });
    const int oldest = roots[0];
    for (size_t k = 1; k < roots.size(); ++k) {
      const double p = h[v] - h[birth[roots[k]]];
      if (p < merge_below) {
        s.persistence[birth[roots[k]]] = p;
        uf.parent[roots[k]] = oldest;
        ++s.merges;
      }
    }
    uf.parent[v] = oldest;
  }
  s.label.resize(n);
  for (int v = 0; v < n; ++v) s.label[v] = birth[uf.find(v)];
  return s;
}

}  // namespace

FeatureRegions feature_regions(const TriMesh& mesh, const ConcavityResult& concavity, const RegionOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = mesh.num_vertices(), m = mesh.num_faces();
  const Eigen::VectorXd& I = concavity.relative;
  const VertexFaces nbrs = vertex_neighbours(mesh.F, n);
  const Eigen::VectorXd areas = face_areas(mesh.V, mesh.F);
  const Eigen::Vector3d centre = surface_centroid(mesh);
  Eigen::VectorXd dist(n);
  for (int i = 0; i < n; ++i) dist[i] = (mesh.V.row(i).transpose() - centre).norm();

  // Sweep order: ascending I, then farther from the centre first (a limb's tip before its base).
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    if (I[a] != I[b]) return I[a] < I[b];
    if (dist[a] != dist[b]) return dist[a] > dist[b];
    return a < b;
  });
  std::vector<int> pos(n);
  for (int k = 0; k < n; ++k) pos[order[k]] = k;
  // The two faces of every edge (i < j; f0 holds i -> j), once, sorted by (i, j): for the creases
  // here and the shared boundary lengths of the merge below.
  struct EdgeFaces {
    int i, j, f0, f1;
  };
  std::vector<EdgeFaces> edge_faces;
  {
    std::map<std::pair<int, int>, std::array<int, 2>> by_edge;
    for (int f = 0; f < m; ++f)
      for (int k = 0; k < 3; ++k) {
        const int i = mesh.F(f, k), j = mesh.F(f, (k + 1) % 3);
        by_edge[{std::min(i, j), std::max(i, j)}][i < j ? 0 : 1] = f;
      }
    edge_faces.reserve(by_edge.size());
    for (const auto& [e, fs] : by_edge) edge_faces.push_back({e.first, e.second, fs[0], fs[1]});
  }
  // Creases: edges whose two faces' normals differ by more than the crease angle.
  const double cos_crease = std::cos(opt.crease_angle_deg * M_PI / 180.0);
  std::unordered_set<long long> crease_edges;
  auto key = [n](int i, int j) { return static_cast<long long>(std::min(i, j)) * n + std::max(i, j); };
  {
    auto normal = [&](int f) {
      const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
      return Eigen::Vector3d((b - a).cross(c - a).normalized());
    };
    for (const EdgeFaces& e : edge_faces)
      if (normal(e.f0).dot(normal(e.f1)) < cos_crease) crease_edges.insert(key(e.i, e.j));
  }
  auto crease = [&](int u, int v) { return !crease_edges.empty() && crease_edges.count(key(u, v)) > 0; };
  const Sweep minima = sweep(order, pos, I, nbrs, crease, opt.merge_persistence);

  FeatureRegions out;
  out.minima = minima.births;
  out.merged_by_persistence = minima.merges;

  // Faces: the label of the majority of their corners, else of the corner earliest in the sweep.
  std::vector<int> face_label(m);
  for (int f = 0; f < m; ++f) {
    const int a = minima.label[mesh.F(f, 0)], b = minima.label[mesh.F(f, 1)], c = minima.label[mesh.F(f, 2)];
    if (a == b || a == c) face_label[f] = a;
    else if (b == c) face_label[f] = b;
    else {
      int best = mesh.F(f, 0);
      for (int k = 1; k < 3; ++k)
        if (pos[mesh.F(f, k)] < pos[best]) best = mesh.F(f, k);
      face_label[f] = minima.label[best];
    }
  }

  // Small regions merged into the neighbour with the longest shared boundary, smallest first.
  std::map<int, double> area;  // label -> area
  for (int f = 0; f < m; ++f) area[face_label[f]] += areas[f];
  std::map<std::pair<int, int>, double> shared;  // (lo, hi) labels -> boundary length
  for (const EdgeFaces& e : edge_faces) {
    const int la = face_label[e.f0], lb = face_label[e.f1];
    if (la != lb) shared[{std::min(la, lb), std::max(la, lb)}] += (mesh.V.row(e.i) - mesh.V.row(e.j)).norm();
  }
  const double total_area = areas.sum();
  // Values equal up to rounding (a symmetric shape, or the same shape moved) compare as equal and
  // fall back to the sweep position, so that rounding noise does not pick the order.
  auto less = [](double x, double y) { return x < y - 1e-9 * std::max(std::abs(x), std::abs(y)); };
  std::map<int, int> merged_into;
  for (;;) {
    int small = -1;
    for (const auto& [l, a] : area)
      if (a < opt.min_area_fraction * total_area &&
          (small < 0 || less(a, area[small]) || (!less(area[small], a) && pos[l] < pos[small])))
        small = l;
    if (small < 0) break;
    int target = -1;
    double best_len = -1;
    for (const auto& [key, len] : shared) {
      if (key.first != small && key.second != small) continue;
      const int other = key.first == small ? key.second : key.first;
      if (target < 0 || less(best_len, len) || (!less(len, best_len) && pos[other] < pos[target]))
        target = other, best_len = len;
    }
    if (target < 0) break;  // the only region left
    area[target] += area[small];
    area.erase(small);
    merged_into[small] = target;
    std::map<std::pair<int, int>, double> next;
    for (const auto& [key, len] : shared) {
      int a = key.first == small ? target : key.first, b = key.second == small ? target : key.second;
      if (a != b) next[{std::min(a, b), std::max(a, b)}] += len;
    }
    shared.swap(next);
    ++out.merged_small;
  }
  auto resolve = [&](int l) {
    for (auto it = merged_into.find(l); it != merged_into.end(); it = merged_into.find(l)) l = it->second;
    return l;
  };

  // Region ids by decreasing area (ties: earlier birth in the sweep).
  std::vector<int> labels;
  for (const auto& [l, a] : area) labels.push_back(l);
  std::sort(labels.begin(), labels.end(), [&](int a, int b) {
    if (less(area[b], area[a])) return true;
    if (less(area[a], area[b])) return false;
    return pos[a] < pos[b];
  });
  std::map<int, int> id;
  for (size_t k = 0; k < labels.size(); ++k) id[labels[k]] = static_cast<int>(k);
  const int R = static_cast<int>(labels.size());
  out.face_region.resize(m);
  for (int f = 0; f < m; ++f) out.face_region[f] = id[resolve(face_label[f])];

  // Vertices: their own label where it still holds faces, else the region of most of their faces.
  const VertexFaces vf = vertex_faces(mesh.F, n);
  out.vertex_region.assign(n, -1);
  std::vector<int> count(R, 0);
  for (int v = 0; v < n; ++v) {
    const int own = resolve(minima.label[v]);
    if (id.count(own)) {
      out.vertex_region[v] = id[own];
      continue;
    }
    int best = -1;
    for (int k = vf.ptr[v]; k < vf.ptr[v + 1]; ++k) {
      const int r = out.face_region[vf.idx[k]];
      ++count[r];
      if (best < 0 || count[r] > count[best] || (count[r] == count[best] && r < best)) best = r;
    }
    for (int k = vf.ptr[v]; k < vf.ptr[v + 1]; ++k) count[out.face_region[vf.idx[k]]] = 0;
    out.vertex_region[v] = best;
  }

  out.regions.assign(R, Region{});
  for (int f = 0; f < m; ++f) {
    Region& r = out.regions[out.face_region[f]];
    const Eigen::Vector3d c = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))) / 3.0;
    r.area += areas[f];
    r.centroid += areas[f] * c;
    ++r.faces;
  }
  std::vector<int> members(R, 0);
  for (Region& r : out.regions)
    if (r.area > 0) r.centroid /= r.area;
  std::vector<double> best_d(R, std::numeric_limits<double>::infinity());
  for (int v : order) {  // ascending I: the first vertex met in a region is its tip
    const int r = out.vertex_region[v];
    Region& reg = out.regions[r];
    if (reg.tip_vertex < 0) reg.tip_vertex = v, reg.min_intensity = I[v];
    reg.mean_intensity += I[v];
    ++members[r];
    const double d = (mesh.V.row(v).transpose() - reg.centroid).squaredNorm();
    if (d < best_d[r]) best_d[r] = d, reg.centre_vertex = v;
  }
  for (int r = 0; r < R; ++r)
    if (members[r] > 0) out.regions[r].mean_intensity /= members[r];

  // Feature points: the tips, then the persistent maxima of I (descending sweep, elder rule).
  for (const Region& r : out.regions)
    if (r.tip_vertex >= 0) out.feature_points.push_back(r.tip_vertex);
  std::vector<int> down(order.rbegin(), order.rend());
  std::vector<int> pos_down(n);
  for (int k = 0; k < n; ++k) pos_down[down[k]] = k;
  const Eigen::VectorXd negI = -I;
  const Sweep maxima = sweep(down, pos_down, negI, nbrs, [](int, int) { return false; },
                             std::numeric_limits<double>::infinity());
  std::vector<int> peaks;
  for (int v : down)
    if (maxima.persistence[v] >= opt.point_persistence && I[v] > 0) peaks.push_back(v);
  for (int v : peaks)
    if (std::find(out.feature_points.begin(), out.feature_points.end(), v) == out.feature_points.end())
      out.feature_points.push_back(v);
  out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace sm::features
