#include "shapes.hpp"

#include "problem.hpp"  // det3
#include "topology.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

namespace sm::shapes {

namespace {

using Vec3 = Eigen::Vector3d;

Vec3 row(const Points& V, int i) { return V.row(i).transpose(); }


/// Builds a TriMesh from vertex and face lists.
TriMesh make_mesh(const std::vector<Vec3>& verts, const std::vector<std::array<int, 3>>& faces) {
  TriMesh m;
  m.V.resize(static_cast<Eigen::Index>(verts.size()), 3);
  for (size_t i = 0; i < verts.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = verts[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) m.F(static_cast<Eigen::Index>(f), k) = faces[f][k];
  return m;
}

/// Convex polyhedron centred on the origin from its vertices and its edge length: the faces are
/// all vertex triples at mutual distance `edge`, each oriented so that det(a, b, c) > 0 (outward).
TriMesh regular_polyhedron(const std::vector<Vec3>& verts, double edge) {
  const int n = static_cast<int>(verts.size());
  auto is_edge = [&](int i, int j) { return std::abs((verts[i] - verts[j]).norm() - edge) < 1e-9 * edge; };
  std::vector<std::array<int, 3>> faces;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      if (!is_edge(i, j)) continue;
      for (int k = j + 1; k < n; ++k) {
        if (!is_edge(i, k) || !is_edge(j, k)) continue;
        if (det3(verts[i].data(), verts[j].data(), verts[k].data()) > 0)
          faces.push_back({i, j, k});
        else
          faces.push_back({i, k, j});
      }
    }
  return make_mesh(verts, faces);
}

TriMesh icosahedron() {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> v;
  for (double s : {-1.0, 1.0})
    for (double t : {-1.0, 1.0}) {
      v.emplace_back(0, s, t * phi);
      v.emplace_back(s, t * phi, 0);
      v.emplace_back(t * phi, 0, s);
    }
  TriMesh m = regular_polyhedron(v, 2.0);  // edge length 2 before normalisation
  m.V.rowwise().normalize();
  return m;
}

/// One step of 1-to-4 subdivision; new (edge midpoint) vertices are projected to the unit sphere.
TriMesh subdivide_on_sphere(const TriMesh& in) {
  const int nv = in.num_vertices(), nf = in.num_faces();
  const int ne = nf * 3 / 2;
  TriMesh out;
  out.V.resize(nv + ne, 3);
  out.V.topRows(nv) = in.V;
  out.F.resize(4 * static_cast<Eigen::Index>(nf), 3);
  std::unordered_map<std::uint64_t, int> mid;
  mid.reserve(static_cast<size_t>(ne) * 2);
  int next = nv;
  auto midpoint = [&](int a, int b) {
    const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint32_t>(std::max(a, b));
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    out.V.row(next) = (in.V.row(a) + in.V.row(b)).normalized();
    mid.emplace(key, next);
    return next++;
  };
  for (int f = 0; f < nf; ++f) {
    const int a = in.F(f, 0), b = in.F(f, 1), c = in.F(f, 2);
    const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.F.row(4 * f + 0) << a, ab, ca;
    out.F.row(4 * f + 1) << b, bc, ab;
    out.F.row(4 * f + 2) << c, ca, bc;
    out.F.row(4 * f + 3) << ab, bc, ca;
  }
  out.V.conservativeResize(next, 3);
  return out;
}

/// Vertices adjacent to v, in the cyclic order of the faces around v, such that every
/// (v, ring[i], ring[i+1]) is a face. Requires a closed manifold mesh.
std::vector<int> ordered_one_ring(const TriMesh& m, const VertexFaces& vf, int v) {
  std::unordered_map<int, int> next;  // ring[i] -> ring[i+1]
  for (int p = vf.ptr[v]; p < vf.ptr[v + 1]; ++p) {
    const int f = vf.idx[p];
    int k = 0;
    while (m.F(f, k) != v) ++k;
    next[m.F(f, (k + 1) % 3)] = m.F(f, (k + 2) % 3);
  }
  std::vector<int> ring;
  int start = next.begin()->first, cur = start;
  do {
    ring.push_back(cur);
    cur = next.at(cur);
  } while (cur != start && ring.size() <= next.size());
  return ring;
}

/// A deterministic uniform double in [0, 1) from the (standard-specified) mt19937 output stream.
double uniform01(std::mt19937& g) {
  const std::uint64_t hi = g() >> 5, lo = g() >> 6;  // 27 + 26 = 53 bits
  return static_cast<double>((hi << 26) | lo) * (1.0 / 9007199254740992.0);
}

Vec3 random_unit(std::mt19937& g) {
  for (;;) {
    Vec3 p(2 * uniform01(g) - 1, 2 * uniform01(g) - 1, 2 * uniform01(g) - 1);
    const double n2 = p.squaredNorm();
    if (n2 > 1e-4 && n2 <= 1) return p / std::sqrt(n2);
  }
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("sm::shapes: " + what);
}

/// A closed tube of `sides` vertices per ring around a centre line, capped by one apex per end (a
/// cone of height `radius` along the end tangent), outward. frame(i, c, t, n, b) gives ring i's
/// centre, unit tangent, unit normal and binormal; the ring is c + radius (cos a n + sin a b).
TriMesh tube_along(int segments, int sides, double radius,
                   const std::function<void(int, Vec3&, Vec3&, Vec3&, Vec3&)>& frame) {
  std::vector<Vec3> verts;
  verts.reserve(static_cast<size_t>(segments) * sides + 2);
  Vec3 c, t, n, b;
  for (int i = 0; i < segments; ++i) {
    frame(i, c, t, n, b);
    for (int j = 0; j < sides; ++j) {
      const double a = 2 * M_PI * j / sides;
      verts.push_back(c + radius * (std::cos(a) * n + std::sin(a) * b));
    }
  }
  frame(0, c, t, n, b);
  const int apex0 = static_cast<int>(verts.size());
  verts.push_back(c - radius * t);
  frame(segments - 1, c, t, n, b);
  const int apex1 = static_cast<int>(verts.size());
  verts.push_back(c + radius * t);

  std::vector<std::array<int, 3>> faces;
  faces.reserve(2 * static_cast<size_t>(segments) * sides);
  auto at = [&](int i, int j) { return i * sides + (j % sides); };
  for (int i = 0; i + 1 < segments; ++i)
    for (int j = 0; j < sides; ++j) {
      faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  for (int j = 0; j < sides; ++j) {
    faces.push_back({apex0, at(0, j), at(0, j + 1)});
    faces.push_back({apex1, at(segments - 1, j + 1), at(segments - 1, j)});
  }
  TriMesh m = make_mesh(verts, faces);
  // The frame is left- or right-handed depending on the centre line (the sign of a bend); make the
  // orientation outward in either case (all faces share one consistent orientation).
  if (signed_volume(m) < 0) m.F.col(1).swap(m.F.col(2));
  return m;
}

}  // namespace

TriMesh octahedron() {
  std::vector<Vec3> v = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  return regular_polyhedron(v, std::sqrt(2.0));
}

TriMesh icosphere(int level) {
  require(level >= 0 && level <= 10, "icosphere level must be in [0, 10]");
  TriMesh m = icosahedron();
  for (int l = 0; l < level; ++l) m = subdivide_on_sphere(m);
  return m;
}

TriMesh bent_tube(int segments, int sides, double length, double radius, double bend_angle) {
  require(segments >= 2, "bent_tube needs segments >= 2");
  require(sides >= 3, "bent_tube needs sides >= 3");
  require(std::isfinite(length) && length > 0, "bent_tube needs length > 0");
  require(std::isfinite(radius) && radius > 0, "bent_tube needs radius > 0");
  require(std::isfinite(bend_angle) && std::abs(bend_angle) < 2 * M_PI, "bent_tube needs |bend_angle| < 2 pi");
  const bool straight = std::abs(bend_angle) < 1e-9;
  const double R = straight ? 0 : length / bend_angle;  // signed radius of the centre-line arc
  require(straight || std::abs(R) > radius, "bent_tube: arc radius length/bend_angle must exceed the tube radius");
  // Bent by more than a half-turn the two ends approach each other; keep the capped ends apart.
  require(std::abs(bend_angle) <= M_PI || 2 * std::abs(R) * std::sin(std::abs(bend_angle) / 2) > 4 * radius,
          "bent_tube: the ends of the bent tube would touch");

  // Centre-line point, unit tangent and unit normal at arc parameter s in [0, length]. The arc
  // lies in the xz-plane and is symmetric about the z-axis; the binormal is always e_y.
  auto frame = [&](int i, Vec3& c, Vec3& t, Vec3& n, Vec3& b) {
    const double s = length * i / (segments - 1);
    b = Vec3(0, 1, 0);
    if (straight) {
      c = Vec3(s - length / 2, 0, 0), t = Vec3(1, 0, 0), n = Vec3(0, 0, 1);
      return;
    }
    const double th = (s - length / 2) / R;
    c = Vec3(R * std::sin(th), 0, R * (1 - std::cos(th)));
    t = Vec3(std::cos(th), 0, std::sin(th));
    n = Vec3(-std::sin(th), 0, std::cos(th));
  };
  return tube_along(segments, sides, radius, frame);
}

TriMesh coiled_tube(int rings, int sides, double turns, double radius) {
  require(rings >= 2, "coiled_tube needs rings >= 2");
  require(sides >= 3, "coiled_tube needs sides >= 3");
  require(std::isfinite(turns) && turns > 0 && turns <= 100, "coiled_tube needs 0 < turns <= 100");
  require(std::isfinite(radius) && radius > 0 && radius < 0.25, "coiled_tube needs 0 < radius < 0.25");
  // Centre line: the planar spiral at distance 1 + u / (4 pi) from the z axis (u the angle), whose
  // turns are 0.5 apart, so that tubes of radius < 0.25 do not touch; n radial, binormal e_z.
  const double total = 2 * M_PI * turns;
  auto frame = [&](int i, Vec3& c, Vec3& t, Vec3& n, Vec3& b) {
    const double u = total * i / (rings - 1), d = 1.0 + 0.5 * u / (2 * M_PI);
    b = Vec3(0, 0, 1);
    n = Vec3(std::cos(u), std::sin(u), 0);
    t = Vec3(-std::sin(u), std::cos(u), 0);
    c = d * n;
  };
  return tube_along(rings, sides, radius, frame);
}

TriMesh spiky_star(int level, int spikes, double spike_length) {
  require(level >= 1 && level <= 8, "spiky_star level must be in [1, 8]");
  require(spikes >= 0, "spiky_star needs spikes >= 0");
  require(std::isfinite(spike_length) && spike_length > 1, "spiky_star needs spike_length > 1");
  TriMesh base = icosphere(level);
  const int nv = base.num_vertices();
  require(spikes <= nv, "spiky_star: more spikes than vertices");

  // Well-spread spike vertices: farthest-point sampling on the sphere from vertex 0.
  std::vector<int> chosen;
  std::vector<double> dist(nv, 1e300);
  int pick = 0;
  for (int s = 0; s < spikes; ++s) {
    chosen.push_back(pick);
    int best = -1;
    for (int i = 0; i < nv; ++i) {
      dist[i] = std::min(dist[i], (base.V.row(i) - base.V.row(pick)).squaredNorm());
      if (best < 0 || dist[i] > dist[best]) best = i;
    }
    pick = best;
  }
  // The closed stars (vertex + one-ring) of the spike vertices must be disjoint.
  const VertexFaces nb = vertex_neighbours(base.F, nv);
  std::vector<int> owner(nv, -1);
  for (int s = 0; s < spikes; ++s) {
    const int v = chosen[s];
    require(owner[v] < 0, "spiky_star: too many spikes for this level (spike stars overlap)");
    owner[v] = s;
    for (int p = nb.ptr[v]; p < nb.ptr[v + 1]; ++p) {
      require(owner[nb.idx[p]] < 0 || owner[nb.idx[p]] == s,
              "spiky_star: too many spikes for this level (spike stars overlap)");
      owner[nb.idx[p]] = s;
    }
  }

  // Each spike: the one-ring of v is the base ring; `rings` tapered copies of it rise along the
  // spike axis and v itself becomes the tip. Spacing of the rings ~ the mesh edge length.
  const double edge = (base.V.row(base.F(0, 0)) - base.V.row(base.F(0, 1))).norm();
  const int rings = std::clamp(static_cast<int>(std::lround((spike_length - 1) / edge)), 2, 64);
  const double neck = 0.5;  // the spike's first ring has half the radius of the base ring

  std::vector<Vec3> verts(nv);
  for (int i = 0; i < nv; ++i) verts[i] = row(base.V, i);
  std::vector<char> removed(base.num_faces(), 0);
  std::vector<std::array<int, 3>> faces;
  const VertexFaces vf = vertex_faces(base.F, nv);
  for (int v : chosen) {
    const Vec3 d = row(base.V, v);
    const std::vector<int> ring0 = ordered_one_ring(base, vf, v);
    const int m = static_cast<int>(ring0.size());
    for (int p = vf.ptr[v]; p < vf.ptr[v + 1]; ++p) removed[vf.idx[p]] = 1;
    double h0 = 0;
    for (int u : ring0) h0 += verts[u].dot(d);
    h0 /= m;
    std::vector<int> lower = ring0, upper(m);
    for (int k = 1; k <= rings; ++k) {
      const double h = h0 + (spike_length - h0) * k / (rings + 1);
      const double scale = neck * (1.0 - static_cast<double>(k - 1) / rings);
      for (int i = 0; i < m; ++i) {
        const Vec3 off = verts[ring0[i]] - verts[ring0[i]].dot(d) * d;
        upper[i] = static_cast<int>(verts.size());
        verts.push_back(h * d + scale * off);
      }
      for (int i = 0; i < m; ++i) {
        const int i1 = (i + 1) % m;
        faces.push_back({lower[i], lower[i1], upper[i1]});
        faces.push_back({lower[i], upper[i1], upper[i]});
      }
      lower = upper;
    }
    verts[v] = spike_length * d;  // the tip
    for (int i = 0; i < m; ++i) faces.push_back({v, lower[i], lower[(i + 1) % m]});
  }
  for (int f = 0; f < base.num_faces(); ++f)
    if (!removed[f]) faces.push_back({base.F(f, 0), base.F(f, 1), base.F(f, 2)});
  return make_mesh(verts, faces);
}

TriMesh bumpy_sphere(int level, double amplitude, unsigned seed) {
  require(std::isfinite(amplitude) && std::abs(amplitude) < 1, "bumpy_sphere needs |amplitude| < 1");
  TriMesh m = icosphere(level);
  // Smooth random field on the sphere: the mean of a few plane waves sin(w u.d + p), |field| <= 1,
  // so the radius 1 + amplitude * field stays in [1 - |amplitude|, 1 + |amplitude|].
  std::mt19937 gen(seed);
  constexpr int kWaves = 6;
  Vec3 u[kWaves];
  double w[kWaves], p[kWaves];
  for (int k = 0; k < kWaves; ++k) {
    u[k] = random_unit(gen);
    w[k] = 1.0 + 3.0 * uniform01(gen);
    p[k] = 2 * M_PI * uniform01(gen);
  }
  for (int i = 0; i < m.num_vertices(); ++i) {
    const Vec3 d = row(m.V, i);
    double field = 0;
    for (int k = 0; k < kWaves; ++k) field += std::sin(w[k] * u[k].dot(d) + p[k]);
    field /= kWaves;
    m.V.row(i) = ((1.0 + amplitude * field) * d).transpose();
  }
  return m;
}

}  // namespace sm::shapes
