// Overlay of two spherical triangulations (paper Section 4).
//
// Maths and method.
//  * Predicates. For points x, y, z on the sphere, det(x, y, z) = x . (y x z) > 0 iff z lies to the
//    left of the great circle through x then y (seen from outside). Every combinatorial decision
//    below is the exact sign of such a det on the stored doubles (CGAL's filtered orientation of
//    (origin, x, y, z), the predicate of the certificate). Each det mixes the two maps: two points of
//    one map and one of the other, so after a generic rotation of B none of them is zero.
//  * Faces are positively oriented triangles, each inside an open hemisphere, so a point x is
//    strictly inside face (p, q, r) iff det(p,q,x), det(q,r,x), det(r,p,x) are all > 0; arcs are
//    shorter than pi (det > 0 rules out antipodal edge ends).
//  * Tracing the arc s -> t (an edge of one map) across the faces of the other map W, starting in the
//    face that strictly contains s. In the current face the vertices split into left
//    (det(s,t,w) > 0) and right (< 0); going round the face counter-clockwise there is exactly one
//    edge p -> q with p right and q left: the exit edge. Parametrize the great circle by the angle
//    theta from s (t at theta_t in (0, pi)); the circle of p q meets it at theta_X and theta_X + pi,
//    and the chord of the (hemisphere-small) face ends at theta_X, less than pi after it starts. So
//    det(p, q, t) > 0 iff theta_t < theta_X, i.e. t is in this face (the walk stops, t is located);
//    det(p, q, t) < 0 iff the arc crosses the edge pq: a crossing, the walk continues in the face
//    across pq, whose third vertex w decides the new exit edge (p -> w if w is left, else w -> q).
//    Arcs shorter than pi cross at most once, so a walk crosses each edge of W at most once.
//  * Point location: one vertex of each map is located by a scan of the other map's faces; the
//    others are located by the walks themselves (edges traced in breadth-first order from located
//    vertices), so the whole overlay is O(F_A + F_B + E_A + E_B + K) after the two seed scans.
//  * Both maps' edges are traced (A across B and B across A): the two traces find the same set of
//    crossings (each is the exact geometric truth), the first gives their order along the edges of
//    A, the second along the edges of B. Crossing (u v, p q) with p left of u -> v has u right of
//    p -> q (the four points are in counter-clockwise order u, q, v, p around the crossing); this
//    is checked for every crossing.
//  * Merged graph: every edge is split at its crossings into segments; each segment has two
//    half-edges. next(h) (the face-on-the-left successor): arriving at a vertex of A along an edge
//    w -> y of A, continue along y -> z of the face (w, y, z) of A (a vertex of A is strictly inside a
//    face of B, so only edges of A meet there), likewise for B; arriving at a crossing along the A
//    edge u -> v, turn left onto the B edge towards its end left of u -> v (symmetrically for B).
//    The faces of this graph are the regions (face of A) n (face of B); each is strictly convex
//    (its corners are corners of A or B faces or crossings of two arcs at a nonzero angle), so a
//    fan from any corner triangulates it counter-clockwise. Euler: V - E + R = 2 and sum of the
//    region sizes = 2E give 2E - 2R = 2V - 4 triangles.
//  * Degeneracies (a zero det: a vertex on an arc's great circle inside a visited face, a vertex on
//    an edge or vertex, overlapping arcs) abort the attempt; S_B is rotated by a seeded random small
//    rotation and the overlay retried. The rotated B must still pass the exact orientation test.
//  * Crossing point of arcs u v and p q: X = (u x v) x (p x q), sign chosen so X . (u + v) > 0,
//    normalized. By the identity (u x v) x (p x q) = det(p,q,u) v - det(p,q,v) u = det(u,v,q) p -
//    det(u,v,p) q, X is the central projection of the chord points with parameters
//    t_uv = |det(p,q,u)| / (|det(p,q,u)| + |det(p,q,v)|) and t_pq = |det(u,v,p)| / (|det(u,v,p)| +
//    |det(u,v,q)|): the positions of the crossing on mesh A and on mesh B.
//  * A point x strictly inside a face (a, b, c) of the other map: gnomonic barycentric coordinates
//    l = (det(x,b,c), det(a,x,c), det(a,b,x)) / sum (x = l_a a + l_b b + l_c c up to scale, i.e. the
//    central projection of x onto the plane through a, b, c), applied to the face's 3D vertices.
//    Points on arc a b get l_c = 0, so the projection is continuous across edges.
#include "overlay.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "certificate.hpp"
#include "errors.hpp"
#include "problem.hpp"  // det3
#include "timing.hpp"

namespace sm {

namespace {

using Clock = std::chrono::steady_clock;

/// Exact sign of det(a, b, c): the certificate's predicate (CGAL's filtered orientation).
inline int orient(const double* a, const double* b, const double* c) { return orientation_sign(a, b, c); }

/// Thrown inside an attempt when an exact predicate is zero: the attempt is retried after a rotation.
struct Degenerate {};

/// Half-edges of a closed triangle mesh: half-edge 3f + k goes from F(f, k) to F(f, k + 1).
struct HalfMesh {
  const int* F = nullptr;
  int nv = 0, nf = 0, ne = 0;
  std::vector<int> twin;       ///< per half-edge
  std::vector<int> edge;       ///< per half-edge: undirected edge id
  std::vector<int> edge_he;    ///< per edge: its canonical half-edge (from < to)
  std::vector<int> vertex_he;  ///< per vertex: one outgoing half-edge

  int from(int h) const { return F[h]; }
  int next(int h) const { return h % 3 == 2 ? h - 2 : h + 1; }
  int prev(int h) const { return h % 3 == 0 ? h + 2 : h - 1; }
  int to(int h) const { return F[next(h)]; }
};

HalfMesh build_half_mesh(const Faces& faces, int nv, const std::string& name) {
  HalfMesh m;
  m.F = faces.data();  // row-major: the corners of face f are F[3f .. 3f+2]
  m.nv = nv;
  m.nf = static_cast<int>(faces.rows());
  const int nh = 3 * m.nf;
  std::vector<int> ptr(static_cast<size_t>(nv) + 1, 0), out(static_cast<size_t>(nh));
  for (int h = 0; h < nh; ++h) ++ptr[m.from(h) + 1];
  for (int v = 0; v < nv; ++v) ptr[v + 1] += ptr[v];
  {
    std::vector<int> fill(ptr.begin(), ptr.end() - 1);
    for (int h = 0; h < nh; ++h) out[fill[m.from(h)]++] = h;
  }
  m.vertex_he.assign(static_cast<size_t>(nv), -1);
  for (int v = 0; v < nv; ++v) {
    if (ptr[v] == ptr[v + 1]) throw InputError("overlay: mesh " + name + ": vertex " + std::to_string(v) + " is in no face");
    m.vertex_he[v] = out[ptr[v]];
  }
  m.twin.assign(static_cast<size_t>(nh), -1);
  for (int h = 0; h < nh; ++h) {
    const int a = m.from(h), b = m.to(h);
    if (a == b) throw InputError("overlay: mesh " + name + ": face " + std::to_string(h / 3) + " repeats a vertex");
    for (int i = ptr[a]; i < ptr[a + 1]; ++i)
      if (out[i] != h && m.to(out[i]) == b)
        throw InputError("overlay: mesh " + name + ": directed edge " + std::to_string(a) + "-" + std::to_string(b) +
                         " is in two faces (non-manifold or inconsistently oriented)");
    for (int i = ptr[b]; i < ptr[b + 1]; ++i)
      if (m.to(out[i]) == a) m.twin[h] = out[i];
    if (m.twin[h] < 0)
      throw InputError("overlay: mesh " + name + ": edge " + std::to_string(a) + "-" + std::to_string(b) +
                       " has one face (mesh not closed)");
  }
  m.edge.assign(static_cast<size_t>(nh), -1);
  for (int h = 0; h < nh; ++h)
    if (m.from(h) < m.to(h)) {
      m.edge[h] = m.edge[m.twin[h]] = m.ne++;
      m.edge_he.push_back(h);
    }
  return m;
}

/// The face of W strictly containing x, by a scan (used for one seed vertex per map).
int seed_locate(const double* x, const HalfMesh& W, const double* PW) {
  for (int f = 0; f < W.nf; ++f) {
    const double *a = PW + 3 * W.F[3 * f], *b = PW + 3 * W.F[3 * f + 1], *c = PW + 3 * W.F[3 * f + 2];
    if (orient(a, b, x) > 0 && orient(b, c, x) > 0 && orient(c, a, x) > 0) return f;
  }
  throw Degenerate{};  // x is on an edge or a vertex of W (a valid map covers every point)
}

/// Walks the arc s -> t across W from face f (strictly containing s). Appends the crossed half-edges
/// (p -> q, p right of s -> t, in the face being left) to crossed and every face visited to faces;
/// returns the face strictly containing t.
int trace_arc(const double* s, const double* t, const HalfMesh& W, const double* PW, int f, std::vector<int>& crossed,
              std::vector<int>& faces) {
  auto P = [&](int v) { return PW + 3 * v; };
  int side[3];
  for (int k = 0; k < 3; ++k)
    if ((side[k] = orient(s, t, P(W.F[3 * f + k]))) == 0) throw Degenerate{};
  int h = -1;
  for (int k = 0; k < 3; ++k)
    if (side[k] < 0 && side[(k + 1) % 3] > 0) h = 3 * f + k;
  if (h < 0) throw std::logic_error("overlay: no exit edge from the start face");
  const size_t limit = crossed.size() + static_cast<size_t>(W.ne);
  for (;;) {
    faces.push_back(f);
    const int st = orient(P(W.from(h)), P(W.to(h)), t);
    if (st > 0) return f;
    if (st == 0) throw Degenerate{};
    crossed.push_back(h);
    if (crossed.size() > limit) throw std::logic_error("overlay: walk crossed an edge twice");
    const int g = W.twin[h];  // q -> p in the next face
    f = g / 3;
    const int n = W.next(g);  // p -> w
    const int sw = orient(s, t, P(W.to(n)));
    if (sw == 0) throw Degenerate{};
    h = sw > 0 ? n : W.prev(g);
  }
}

/// Crossings of the edges of a mesh M with the edges of a mesh W (walks in W's faces).
struct Traced {
  std::vector<int> loc;       ///< per M vertex: the W face strictly containing it
  std::vector<int> ptr;       ///< per M edge e: its crossings are [ptr[e], ptr[e+1]), in canonical order
  std::vector<int> hc;        ///< per crossing: the crossed W half-edge, its origin right of the canonical
                              ///< M edge, in the W face before the crossing
  std::vector<int> seg_face;  ///< per M edge e: the W faces of its ptr[e+1]-ptr[e]+1 segments, at ptr[e]+e
};

Traced trace_edges(const HalfMesh& M, const double* PM, const HalfMesh& W, const double* PW, int seed_face,
                   const std::string& mname) {
  Traced T;
  T.loc.assign(static_cast<size_t>(M.nv), -1);
  std::vector<int> t_start(static_cast<size_t>(M.ne), -1), t_count(static_cast<size_t>(M.ne), 0),
      t_face(static_cast<size_t>(M.ne), 0);
  std::vector<char> t_rev(static_cast<size_t>(M.ne), 0);
  std::vector<int> buf_h, buf_f;
  buf_h.reserve(static_cast<size_t>(2 * M.ne));
  buf_f.reserve(static_cast<size_t>(3 * M.ne));
  std::vector<int> queue;
  queue.reserve(static_cast<size_t>(M.nv));
  T.loc[0] = seed_face;
  queue.push_back(0);
  for (size_t qi = 0; qi < queue.size(); ++qi) {
    const int s = queue[qi];
    const int h0 = M.vertex_he[s];
    int h = h0;
    do {
      const int e = M.edge[h];
      if (t_start[e] < 0) {
        const int t = M.to(h);
        t_start[e] = static_cast<int>(buf_h.size());
        t_face[e] = static_cast<int>(buf_f.size());
        t_rev[e] = h != M.edge_he[e];
        const int f = trace_arc(PM + 3 * s, PM + 3 * t, W, PW, T.loc[s], buf_h, buf_f);
        t_count[e] = static_cast<int>(buf_h.size()) - t_start[e];
        if (T.loc[t] < 0) {
          T.loc[t] = f;
          queue.push_back(t);
        } else if (T.loc[t] != f) {
          throw std::logic_error("overlay: two walks located a vertex in different faces");
        }
      }
      h = M.twin[M.prev(h)];  // next outgoing half-edge around s
    } while (h != h0);
  }
  if (static_cast<int>(queue.size()) != M.nv || std::count(t_start.begin(), t_start.end(), -1) > 0)
    throw InputError("overlay: mesh " + mname + " is not connected (or has a non-manifold vertex)");

  // Canonical order: a walk done from the edge's far end is reversed; its crossed half-edges are
  // replaced by their twins (origin right of the canonical direction, face before the crossing).
  const int K = static_cast<int>(buf_h.size());
  T.ptr.assign(static_cast<size_t>(M.ne) + 1, 0);
  for (int e = 0; e < M.ne; ++e) T.ptr[e + 1] = T.ptr[e] + t_count[e];
  T.hc.resize(static_cast<size_t>(K));
  T.seg_face.resize(static_cast<size_t>(K + M.ne));
  for (int e = 0; e < M.ne; ++e) {
    const int k = t_count[e], base = T.ptr[e], fbase = T.ptr[e] + e;
    if (!t_rev[e]) {
      std::copy(buf_h.begin() + t_start[e], buf_h.begin() + t_start[e] + k, T.hc.begin() + base);
      std::copy(buf_f.begin() + t_face[e], buf_f.begin() + t_face[e] + k + 1, T.seg_face.begin() + fbase);
    } else {
      for (int i = 0; i < k; ++i) T.hc[base + i] = W.twin[buf_h[t_start[e] + k - 1 - i]];
      for (int i = 0; i <= k; ++i) T.seg_face[fbase + i] = buf_f[t_face[e] + k - i];
    }
  }
  return T;
}

void check_input(const TriMesh& mesh, const Points& sphere, const std::string& name) {
  if (sphere.rows() != mesh.V.rows())
    throw InputError("overlay: map " + name + " has " + std::to_string(sphere.rows()) + " points for " +
                     std::to_string(mesh.V.rows()) + " vertices");
  if (mesh.F.rows() < 4) throw InputError("overlay: mesh " + name + " has fewer than 4 faces");
  for (Eigen::Index i = 0; i < mesh.F.size(); ++i)
    if (mesh.F.data()[i] < 0 || mesh.F.data()[i] >= mesh.V.rows())
      throw InputError("overlay: mesh " + name + " has a face index outside [0, " + std::to_string(mesh.V.rows()) + ")");
  const Certificate cert = certify_sphere_map(mesh.F, sphere);
  if (!cert.valid) throw InputError("overlay: map " + name + " is not certified valid:\n" + cert.report());
}

/// Gnomonic barycentric coordinates of x in face f of (F, P), applied to the 3D vertices V: the
/// position; bary receives the normalised coordinates for the corners F(f, 0..2).
Eigen::RowVector3d gnomonic(const double* x, const Faces& F, const Points& P, const Points& V, int f,
                            Eigen::Ref<Eigen::RowVector3d> bary) {
  const int ia = F(f, 0), ib = F(f, 1), ic = F(f, 2);
  const double *a = P.data() + 3 * ia, *b = P.data() + 3 * ib, *c = P.data() + 3 * ic;
  // x is strictly inside (exact), so a slightly negative rounded weight is 0 in truth.
  const double wa = std::max(0.0, det3(x, b, c)), wb = std::max(0.0, det3(a, x, c)), wc = std::max(0.0, det3(a, b, x));
  const double sum = wa + wb + wc;
  if (!(sum > 0)) {  // unreachable for a non-degenerate face; keeps the result finite
    bary << 1, 0, 0;
    return V.row(ia);
  }
  bary << wa / sum, wb / sum, wc / sum;
  // The position from the unnormalised weights, as before the coordinates were exposed (same bits).
  return (wa * V.row(ia) + wb * V.row(ib) + wc * V.row(ic)) / sum;
}

}  // namespace

OverlayResult overlay_spherical_meshes(const TriMesh& a, const Points& sphere_a, const TriMesh& b,
                                       const Points& sphere_b, const OverlayOptions& options) {
  OverlayResult res;
  auto t0 = Clock::now();
  check_input(a, sphere_a, "A");
  check_input(b, sphere_b, "B");
  const HalfMesh A = build_half_mesh(a.F, static_cast<int>(a.V.rows()), "A");
  const HalfMesh B = build_half_mesh(b.F, static_cast<int>(b.V.rows()), "B");
  const int nA = A.nv, nB = B.nv;
  res.time_locate_s += seconds_since(t0);

  // ---- attempts: rotate S_B (from the second on), locate the seeds, trace both ways.
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Points pb;
  Traced TA, TB;
  const double* pa = sphere_a.data();
  for (int attempt = 0;; ++attempt) {
    if (attempt > options.max_retries)
      throw std::runtime_error("overlay: exact degeneracies remain after " + std::to_string(options.max_retries) +
                               " random rotations of map B (seed " + std::to_string(options.seed) + ")");
    t0 = Clock::now();
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if (attempt > 0) {
      Eigen::Vector3d axis;
      do axis = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      while (!(axis.norm() > 1e-3));
      const double angle = std::min(M_PI, options.rotation_angle * std::pow(10.0, attempt - 1));
      R = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
    }
    pb = attempt > 0 ? Points(sphere_b * R.transpose()) : sphere_b;
    bool tracing = false;  // which phase a failed attempt's time belongs to
    try {
      if (attempt > 0)  // rounding the rotated points may flip a nearly flat face
        for (int f = 0; f < B.nf; ++f)
          if (orient(pb.data() + 3 * b.F(f, 0), pb.data() + 3 * b.F(f, 1), pb.data() + 3 * b.F(f, 2)) <= 0)
            throw Degenerate{};
      const int seed_a = seed_locate(pa, B, pb.data());
      const int seed_b = seed_locate(pb.data(), A, pa);
      res.time_locate_s += seconds_since(t0);
      t0 = Clock::now();
      tracing = true;
      TA = trace_edges(A, pa, B, pb.data(), seed_a, "A");
      TB = trace_edges(B, pb.data(), A, pa, seed_b, "B");
      res.retries = attempt;
      res.rotation_b = R;
      break;
    } catch (const Degenerate&) {
    }
    (tracing ? res.time_trace_s : res.time_locate_s) += seconds_since(t0);
  }

  // ---- match the crossings of the two traces (numbered in A's order).
  const int K = static_cast<int>(TA.hc.size());
  if (static_cast<int>(TB.hc.size()) != K)
    throw std::logic_error("overlay: the two traces found different numbers of crossings");
  std::vector<int> c_aedge(static_cast<size_t>(K)), c_bedge(static_cast<size_t>(K)), c_posa(static_cast<size_t>(K)),
      c_posb(static_cast<size_t>(K), -1);
  std::vector<char> c_pleft(static_cast<size_t>(K));  // the canonical origin p of the B edge is left of A's u -> v
  for (int e = 0; e < A.ne; ++e)
    for (int c = TA.ptr[e]; c < TA.ptr[e + 1]; ++c) {
      const int hb = TA.hc[c], eb = B.edge[hb];
      c_aedge[c] = e, c_bedge[c] = eb, c_posa[c] = c - TA.ptr[e];
      c_pleft[c] = B.edge_he[eb] != hb;
    }
  // Crossings grouped by B edge; within a group in increasing A edge (counting sort is stable).
  std::vector<int> gptr(static_cast<size_t>(B.ne) + 1, 0), group(static_cast<size_t>(K));
  for (int c = 0; c < K; ++c) ++gptr[c_bedge[c] + 1];
  for (int e = 0; e < B.ne; ++e) gptr[e + 1] += gptr[e];
  {
    std::vector<int> fill(gptr.begin(), gptr.end() - 1);
    for (int c = 0; c < K; ++c) group[fill[c_bedge[c]]++] = c;
  }
  std::vector<int> cb_list(static_cast<size_t>(K));  // per B edge, its crossings in B's order
  for (int eb = 0; eb < B.ne; ++eb) {
    if (gptr[eb + 1] - gptr[eb] != TB.ptr[eb + 1] - TB.ptr[eb])
      throw std::logic_error("overlay: the two traces disagree on an edge of B");
    for (int j = TB.ptr[eb]; j < TB.ptr[eb + 1]; ++j) {
      const int ha = TB.hc[j], ea = A.edge[ha];
      const auto first = group.begin() + gptr[eb], last = group.begin() + gptr[eb + 1];
      const auto it = std::lower_bound(first, last, ea, [&](int c, int x) { return c_aedge[c] < x; });
      if (it == last || c_aedge[*it] != ea || c_posb[*it] >= 0)
        throw std::logic_error("overlay: a crossing of one trace is missing in the other");
      const bool u_left = A.edge_he[ea] != ha;
      if (u_left == static_cast<bool>(c_pleft[*it]))
        throw std::logic_error("overlay: the two traces disagree on a crossing's orientation");
      c_posb[*it] = j - TB.ptr[eb];
      cb_list[j] = *it;
    }
  }
  res.time_trace_s += seconds_since(t0);

  // ---- merged half-edge graph. Segments: A edge e has k+1 at segA(e) = TA.ptr[e] + e, B edge eb at
  // nsegA + TB.ptr[eb] + eb; segment s has half-edges 2s (canonical direction) and 2s + 1.
  t0 = Clock::now();
  const int nV = nA + nB + K;
  const int nsegA = A.ne + K, nseg = nsegA + B.ne + K, nhe = 2 * nseg;
  auto segA = [&](int e) { return TA.ptr[e] + e; };
  auto segB = [&](int e) { return nsegA + TB.ptr[e] + e; };
  auto kA = [&](int e) { return TA.ptr[e + 1] - TA.ptr[e]; };
  auto kB = [&](int e) { return TB.ptr[e + 1] - TB.ptr[e]; };
  auto outA = [&](int h) {  // merged half-edge leaving from(h) along the A half-edge h
    const int e = A.edge[h];
    return h == A.edge_he[e] ? 2 * segA(e) : 2 * (segA(e) + kA(e)) + 1;
  };
  auto outB = [&](int h) {
    const int e = B.edge[h];
    return h == B.edge_he[e] ? 2 * segB(e) : 2 * (segB(e) + kB(e)) + 1;
  };
  std::vector<int> origin(static_cast<size_t>(nhe)), next(static_cast<size_t>(nhe)), seg_edge(static_cast<size_t>(nseg));
  for (int e = 0; e < A.ne; ++e) {
    const int he = A.edge_he[e], k = kA(e), s0 = segA(e);
    auto node = [&](int i) { return i == 0 ? A.from(he) : (i == k + 1 ? A.to(he) : nA + nB + TA.ptr[e] + i - 1); };
    for (int j = 0; j <= k; ++j) {
      const int s = s0 + j, hf = 2 * s, hb = 2 * s + 1;
      seg_edge[s] = e;
      origin[hf] = node(j), origin[hb] = node(j + 1);
      if (j == k) {
        next[hf] = outA(A.next(he));
      } else {  // arriving at a crossing along u -> v: turn onto the B end left of u -> v
        const int c = TA.ptr[e] + j, sb = segB(c_bedge[c]) + c_posb[c];
        next[hf] = c_pleft[c] ? 2 * sb + 1 : 2 * (sb + 1);
      }
      if (j == 0) {
        next[hb] = outA(A.next(A.twin[he]));
      } else {  // along v -> u: the B end right of u -> v
        const int c = TA.ptr[e] + j - 1, sb = segB(c_bedge[c]) + c_posb[c];
        next[hb] = c_pleft[c] ? 2 * (sb + 1) : 2 * sb + 1;
      }
    }
  }
  for (int e = 0; e < B.ne; ++e) {
    const int he = B.edge_he[e], k = kB(e), s0 = segB(e);
    auto node = [&](int i) {
      return i == 0 ? nA + B.from(he) : (i == k + 1 ? nA + B.to(he) : nA + nB + cb_list[TB.ptr[e] + i - 1]);
    };
    for (int j = 0; j <= k; ++j) {
      const int s = s0 + j, hf = 2 * s, hb = 2 * s + 1;
      seg_edge[s] = e;
      origin[hf] = node(j), origin[hb] = node(j + 1);
      if (j == k) {
        next[hf] = outB(B.next(he));
      } else {  // along p -> q: the A end left of p -> q, which is u iff p is not left of u -> v
        const int c = cb_list[TB.ptr[e] + j], sa = segA(c_aedge[c]) + c_posa[c];
        next[hf] = !c_pleft[c] ? 2 * sa + 1 : 2 * (sa + 1);
      }
      if (j == 0) {
        next[hb] = outB(B.next(B.twin[he]));
      } else {
        const int c = cb_list[TB.ptr[e] + j - 1], sa = segA(c_aedge[c]) + c_posa[c];
        next[hb] = !c_pleft[c] ? 2 * (sa + 1) : 2 * sa + 1;
      }
    }
  }
  // Faces of A and of B to the left of a merged half-edge.
  auto left_faces = [&](int h) {
    const int s = h / 2;
    const bool fwd = h % 2 == 0;
    const int e = seg_edge[s];
    if (s < nsegA) return std::pair<int, int>((fwd ? A.edge_he[e] : A.twin[A.edge_he[e]]) / 3, TA.seg_face[s]);
    return std::pair<int, int>(TB.seg_face[s - nsegA], (fwd ? B.edge_he[e] : B.twin[B.edge_he[e]]) / 3);
  };

  // ---- regions and their fans.
  const int nF = 2 * nV - 4;
  std::vector<int> tris;
  tris.reserve(3 * static_cast<size_t>(nF));
  res.face_a.reserve(static_cast<size_t>(nF));
  res.face_b.reserve(static_cast<size_t>(nF));
  std::vector<char> seen(static_cast<size_t>(nhe), 0);
  std::vector<int> poly;
  for (int h0 = 0; h0 < nhe; ++h0) {
    if (seen[h0]) continue;
    const std::pair<int, int> faces = left_faces(h0);
    poly.clear();
    int h = h0;
    do {
      if (seen[h] || left_faces(h) != faces) throw std::logic_error("overlay: a region is not in one face of A and B");
      seen[h] = 1;
      poly.push_back(origin[h]);
      h = next[h];
    } while (h != h0);
    if (poly.size() < 3) throw std::logic_error("overlay: a region with fewer than three corners");
    for (size_t i = 1; i + 1 < poly.size(); ++i) {
      tris.insert(tris.end(), {poly[0], poly[i], poly[i + 1]});
      res.face_a.push_back(faces.first);
      res.face_b.push_back(faces.second);
    }
  }
  if (static_cast<int>(res.face_a.size()) != nF)
    throw std::logic_error("overlay: the merged mesh does not have 2V - 4 faces");
  res.on_a.F = Eigen::Map<const Faces>(tris.data(), nF, 3);
  res.on_b.F = res.on_a.F;
  res.time_triangulate_s = seconds_since(t0);

  // ---- positions on the sphere, on A and on B.
  t0 = Clock::now();
  res.num_a_vertices = nA, res.num_b_vertices = nB, res.num_intersections = K;
  res.sphere.resize(nV, 3);
  res.on_a.V.resize(nV, 3);
  res.on_b.V.resize(nV, 3);
  res.a_in_b_face = TA.loc;  // every vertex was located by the traces (the seeds by their scan)
  res.b_in_a_face = TB.loc;
  res.a_in_b_bary.resize(nA, 3);
  res.b_in_a_bary.resize(nB, 3);
  res.a_source.resize(nV, 3);
  res.b_source.resize(nV, 3);
  res.a_weight = Points::Zero(nV, 3);
  res.b_weight = Points::Zero(nV, 3);
  for (int i = 0; i < nA; ++i) {
    res.sphere.row(i) = sphere_a.row(i);
    res.on_a.V.row(i) = a.V.row(i);
    res.on_b.V.row(i) = gnomonic(pa + 3 * i, b.F, pb, b.V, TA.loc[i], res.a_in_b_bary.row(i));
    res.a_source.row(i) << i, i, i;
    res.a_weight(i, 0) = 1;
    res.b_source.row(i) = b.F.row(TA.loc[i]);
    res.b_weight.row(i) = res.a_in_b_bary.row(i);
  }
  for (int j = 0; j < nB; ++j) {
    res.sphere.row(nA + j) = pb.row(j);
    res.on_a.V.row(nA + j) = gnomonic(pb.data() + 3 * j, a.F, sphere_a, a.V, TB.loc[j], res.b_in_a_bary.row(j));
    res.on_b.V.row(nA + j) = b.V.row(j);
    res.a_source.row(nA + j) = a.F.row(TB.loc[j]);
    res.a_weight.row(nA + j) = res.b_in_a_bary.row(j);
    res.b_source.row(nA + j) << j, j, j;
    res.b_weight(nA + j, 0) = 1;
  }
  for (int c = 0; c < K; ++c) {
    const int ha = A.edge_he[c_aedge[c]], hb = B.edge_he[c_bedge[c]];
    const int iu = A.from(ha), iv = A.to(ha), ip = B.from(hb), iq = B.to(hb);
    const double *u = pa + 3 * iu, *v = pa + 3 * iv, *p = pb.data() + 3 * ip, *q = pb.data() + 3 * iq;
    const double dpu = std::abs(det3(p, q, u)), dpv = std::abs(det3(p, q, v));
    const double duvp = std::abs(det3(u, v, p)), duvq = std::abs(det3(u, v, q));
    const double t = dpu + dpv > 0 ? dpu / (dpu + dpv) : 0.5, r = duvp + duvq > 0 ? duvp / (duvp + duvq) : 0.5;
    res.on_a.V.row(nA + nB + c) = (1 - t) * a.V.row(iu) + t * a.V.row(iv);
    res.on_b.V.row(nA + nB + c) = (1 - r) * b.V.row(ip) + r * b.V.row(iq);
    res.a_source.row(nA + nB + c) << iu, iv, iu;
    res.a_weight.row(nA + nB + c) << 1 - t, t, 0;
    res.b_source.row(nA + nB + c) << ip, iq, ip;
    res.b_weight.row(nA + nB + c) << 1 - r, r, 0;
    const Eigen::Vector3d U(u[0], u[1], u[2]), W(v[0], v[1], v[2]), Pp(p[0], p[1], p[2]), Q(q[0], q[1], q[2]);
    Eigen::Vector3d X = U.cross(W).cross(Pp.cross(Q));
    if (X.dot(U + W) < 0) X = -X;
    res.sphere.row(nA + nB + c) = X.normalized().transpose();
  }
  res.time_project_s = seconds_since(t0);
  return res;
}

namespace {

using Sources = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Row m of the result: sum_k weight(m, k) * values.row(source(m, k)), on row-major storage.
template <int C>
Eigen::Matrix<double, Eigen::Dynamic, C, Eigen::RowMajor> carry_rows(
    const Sources& source, const Points& weight, const Eigen::Matrix<double, Eigen::Dynamic, C, Eigen::RowMajor>& values) {
  Eigen::Matrix<double, Eigen::Dynamic, C, Eigen::RowMajor> out(source.rows(), values.cols());
  const Eigen::Index nc = values.cols();
  for (Eigen::Index m = 0; m < source.rows(); ++m) {
    const double* v0 = values.data() + nc * source(m, 0);
    const double* v1 = values.data() + nc * source(m, 1);
    const double* v2 = values.data() + nc * source(m, 2);
    const double w0 = weight(m, 0), w1 = weight(m, 1), w2 = weight(m, 2);
    double* o = out.data() + nc * m;
    for (Eigen::Index c = 0; c < nc; ++c) o[c] = w0 * v0[c] + w1 * v1[c] + w2 * v2[c];
  }
  return out;
}

// One side's attributes on the merged mesh (see carry_attributes).
// Texture coordinates: a vertex of the input whose corners all have the same coordinates is off any
// seam; a merged vertex whose sources (with nonzero weight) are all off seams has one value,
// computed once into row m of the output (sequential passes; a corner's row is then its vertex's).
// The corners of the other merged vertices take their value from the containing face's corners:
// such a corner's value depends only on its vertex m and which coordinate rows its sources have in
// that face (its key); corners with the same (m, key) share one row, appended after the first nv.
SurfaceAttributes carry_side(const OverlayResult& o, const Faces& F, const SurfaceAttributes& in, const Sources& source,
                             const Points& weight, const std::vector<int>& face_of) {
  SurfaceAttributes out;
  out.material = in.material;
  out.texture = in.texture;
  const Eigen::Index nv = source.rows(), nf = o.on_a.F.rows();
  if (in.has_colour()) {
    out.colour = carry_rows<4>(source, weight, in.colour);
    for (Eigen::Index i = 0; i < out.colour.size(); ++i)  // rounding of a convex combination
      out.colour.data()[i] = std::clamp(out.colour.data()[i], 0.0, 1.0);
  }
  if (!in.has_uv()) return out;
  // The input's seam vertices and every other vertex's one coordinate row.
  const Eigen::Index ni = F.maxCoeff() + 1;
  std::vector<int> vertex_row(static_cast<size_t>(ni), -1);
  std::vector<char> input_seam(static_cast<size_t>(ni), 0), seam_face(static_cast<size_t>(F.rows()), 0);
  bool any_seam = false;
  for (Eigen::Index g = 0; g < F.rows(); ++g)
    for (int k = 0; k < 3; ++k) {
      int& r = vertex_row[static_cast<size_t>(F(g, k))];
      const int t = in.uv_faces(g, k);
      if (r < 0) r = t;
      else if (r != t && in.uv.row(r) != in.uv.row(t)) input_seam[static_cast<size_t>(F(g, k))] = 1, any_seam = true;
    }
  for (Eigen::Index g = 0; g < F.rows() && any_seam; ++g)  // the faces whose merged faces may have seam corners
    seam_face[static_cast<size_t>(g)] = input_seam[static_cast<size_t>(F(g, 0))] || input_seam[static_cast<size_t>(F(g, 1))] ||
                                        input_seam[static_cast<size_t>(F(g, 2))];
  TexCoords uv(nv, 2);  // rows of the seam vertices' keyed corners follow in extra
  std::vector<double> extra;
  std::vector<char> seam(static_cast<size_t>(nv), 0);
  for (Eigen::Index m = 0; m < nv; ++m) {
    double u = 0, v = 0;
    for (int j = 0; j < 3; ++j) {
      const double w = weight(m, j);
      if (w == 0) continue;
      const int src = source(m, j);
      if (input_seam[static_cast<size_t>(src)]) seam[static_cast<size_t>(m)] = 1;
      const int r = vertex_row[static_cast<size_t>(src)];
      u += w * in.uv(r, 0), v += w * in.uv(r, 1);
    }
    uv(m, 0) = u, uv(m, 1) = v;
  }
  out.uv_faces = o.on_a.F;  // off seams: a corner's row is its merged vertex
  using Key = std::array<int, 3>;  // per source: its coordinate row in the containing face, -1 when its weight is 0
  std::vector<std::pair<Key, int>> rows;  // the seam vertices' (key, row), chained per vertex
  std::vector<int> head(static_cast<size_t>(nv), -1), next;
  for (Eigen::Index f = 0; f < nf && any_seam; ++f) {
    const int g = face_of[static_cast<size_t>(f)];  // the input face containing merged face f
    if (!seam_face[static_cast<size_t>(g)]) continue;  // a seam vertex's sources are corners of g
    for (int k = 0; k < 3; ++k) {
      const int m = o.on_a.F(f, k);
      if (!seam[static_cast<size_t>(m)]) continue;
      Key key = {-1, -1, -1};
      for (int j = 0; j < 3; ++j) {
        if (weight(m, j) == 0) continue;
        int slot = 0;
        while (slot < 3 && F(g, slot) != source(m, j)) ++slot;
        if (slot == 3) throw std::logic_error("carry_attributes: a merged vertex's source is not a corner of its face");
        key[static_cast<size_t>(j)] = in.uv_faces(g, slot);
      }
      int row = -1;
      for (int q = head[static_cast<size_t>(m)]; q >= 0 && row < 0; q = next[static_cast<size_t>(q)])
        if (rows[static_cast<size_t>(q)].first == key) row = rows[static_cast<size_t>(q)].second;
      if (row < 0) {
        row = static_cast<int>(nv + static_cast<Eigen::Index>(extra.size() / 2));
        double u = 0, v = 0;
        for (int j = 0; j < 3; ++j)
          if (key[static_cast<size_t>(j)] >= 0) {
            u += weight(m, j) * in.uv(key[static_cast<size_t>(j)], 0);
            v += weight(m, j) * in.uv(key[static_cast<size_t>(j)], 1);
          }
        extra.push_back(u), extra.push_back(v);
        rows.emplace_back(key, row);
        next.push_back(head[static_cast<size_t>(m)]);
        head[static_cast<size_t>(m)] = static_cast<int>(rows.size()) - 1;
      }
      out.uv_faces(f, k) = row;
    }
  }
  if (!extra.empty()) {
    uv.conservativeResize(nv + static_cast<Eigen::Index>(extra.size() / 2), 2);
    uv.bottomRows(static_cast<Eigen::Index>(extra.size() / 2)) =
        Eigen::Map<const TexCoords>(extra.data(), static_cast<Eigen::Index>(extra.size() / 2), 2);
  }
  out.uv = std::move(uv);
  return out;
}

}  // namespace

Eigen::MatrixXd carry_vertex_values(const OverlayResult& o, bool side_b, const Eigen::MatrixXd& values) {
  const int n = side_b ? o.num_b_vertices : o.num_a_vertices;
  if (values.rows() != n)
    throw std::invalid_argument("carry_vertex_values: " + std::to_string(values.rows()) + " rows for the " + std::to_string(n) +
                                " vertices of " + (side_b ? "B" : "A"));
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows = values;
  return side_b ? carry_rows<Eigen::Dynamic>(o.b_source, o.b_weight, rows) : carry_rows<Eigen::Dynamic>(o.a_source, o.a_weight, rows);
}

MergedAttributes carry_attributes(const OverlayResult& o, const Faces& faces_a, const SurfaceAttributes& attributes_a,
                                  const Faces& faces_b, const SurfaceAttributes& attributes_b) {
  const auto t0 = Clock::now();
  MergedAttributes r;
  r.a = carry_side(o, faces_a, attributes_a, o.a_source, o.a_weight, o.face_a);
  r.b = carry_side(o, faces_b, attributes_b, o.b_source, o.b_weight, o.face_b);
  r.time_s = seconds_since(t0);
  return r;
}

}  // namespace sm
