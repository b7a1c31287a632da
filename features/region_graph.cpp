#include "region_graph.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>
#include <queue>

namespace sm::features {

std::vector<double> edge_geodesics(const TriMesh& mesh, const VertexFaces& nb, int source, const std::vector<int>& targets) {
  const int n = mesh.num_vertices();
  std::vector<double> d(n, std::numeric_limits<double>::infinity());
  std::vector<char> settled(n, 0), wanted(n, 0);
  int left = 0;
  for (int t : targets)
    if (!wanted[t]) wanted[t] = 1, ++left;
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  d[source] = 0;
  q.push({0, source});
  while (!q.empty() && left > 0) {
    const auto [dv, v] = q.top();
    q.pop();
    if (settled[v]) continue;
    settled[v] = 1;
    if (wanted[v]) --left;
    for (int k = nb.ptr[v]; k < nb.ptr[v + 1]; ++k) {
      const int u = nb.idx[k];
      const double du = dv + (mesh.V.row(u) - mesh.V.row(v)).norm();
      if (du < d[u]) d[u] = du, q.push({du, u});
    }
  }
  return d;
}

RegionGraph region_graph(const TriMesh& mesh, const FeatureRegions& fr, const RegionGraphOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  RegionGraph g;
  const int R = static_cast<int>(fr.regions.size());
  std::map<std::pair<int, int>, double> shared;
  std::map<std::pair<int, int>, int> edge_face;  // first face seen of every mesh edge
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int i = mesh.F(f, k), j = mesh.F(f, (k + 1) % 3);
      const auto key = std::make_pair(std::min(i, j), std::max(i, j));
      auto [it, inserted] = edge_face.emplace(key, f);
      if (inserted) continue;
      const int ra = fr.face_region[it->second], rb = fr.face_region[f];
      if (ra != rb) shared[{std::min(ra, rb), std::max(ra, rb)}] += (mesh.V.row(i) - mesh.V.row(j)).norm();
    }
  const VertexFaces nb = vertex_neighbours(mesh.F, mesh.num_vertices());
  std::vector<std::vector<int>> adj(R);
  for (const auto& [key, len] : shared) adj[key.first].push_back(key.second);
  for (const auto& [key, len] : shared) {
    RegionEdge e;
    e.a = key.first, e.b = key.second, e.shared_boundary = len;
    g.edges.push_back(e);
  }
  for (int a = 0; a < R; ++a) {
    if (adj[a].empty()) continue;
    std::vector<int> targets;
    for (int b : adj[a]) targets.push_back(fr.regions[b].centre_vertex);
    const std::vector<double> d = edge_geodesics(mesh, nb, fr.regions[a].centre_vertex, targets);
    for (RegionEdge& e : g.edges)
      if (e.a == a) e.geodesic = d[fr.regions[e.b].centre_vertex];
  }
  std::vector<double> lengths;
  for (const RegionEdge& e : g.edges) lengths.push_back(e.geodesic);
  if (!lengths.empty()) {
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    g.median_geodesic = lengths[lengths.size() / 2];
  }
  g.degree.assign(R, 0);
  for (RegionEdge& e : g.edges) {
    e.kept = e.geodesic <= opt.reduce_factor * g.median_geodesic;
    if (!e.kept) {
      ++g.removed;
      continue;
    }
    ++g.degree[e.a];
    ++g.degree[e.b];
  }
  g.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return g;
}

}  // namespace sm::features
