// Coarse-to-fine start: see multilevel.hpp for the method.
#include "multilevel.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "certificate.hpp"
#include "decimate.hpp"
#include "solver.hpp"
#include "timing.hpp"

namespace sm {
namespace {

using Clock = std::chrono::steady_clock;
using Vec3 = Eigen::Vector3d;
using Tri = std::array<int, 3>;

// The progressive mesh of a collapse sequence: the faces of the input with their vertices mapped
// through the collapses done so far. undo(i) re-creates the state before collapse i.
class ProgressiveMesh {
 public:
  ProgressiveMesh(const TriMesh& mesh, std::vector<Collapse> seq) : seq_(std::move(seq)) {
    const int n = mesh.num_vertices(), m = mesh.num_faces();
    cur_.resize(static_cast<size_t>(m));
    alive_.assign(static_cast<size_t>(m), 1);
    active_.assign(static_cast<size_t>(n), 1);
    std::vector<std::vector<int>> inc(static_cast<size_t>(n));
    for (int f = 0; f < m; ++f)
      for (int k = 0; k < 3; ++k) {
        cur_[f][k] = mesh.F(f, k);
        inc[mesh.F(f, k)].push_back(f);
      }
    offsets_.reserve(seq_.size() + 1);
    offsets_.push_back(0);
    for (const Collapse& c : seq_) {
      for (const int f : inc[c.removed]) {
        if (!alive_[f]) continue;
        auto& t = cur_[f];
        int slot = -1;
        bool has_kept = false;
        for (int k = 0; k < 3; ++k) {
          if (t[k] == c.removed) slot = k;
          if (t[k] == c.kept) has_kept = true;
        }
        if (slot < 0) continue;  // stale entry
        if (has_kept) {
          alive_[f] = 0;
          changes_.push_back({f, -1});
        } else {
          t[slot] = c.kept;
          inc[c.kept].push_back(f);
          changes_.push_back({f, slot});
        }
      }
      std::vector<int>().swap(inc[c.removed]);
      active_[c.removed] = 0;
      offsets_.push_back(changes_.size());
    }
    undone_ = static_cast<int>(seq_.size());
    active_count_ = n - undone_;
  }

  int steps_left() const { return undone_; }
  int active_count() const { return active_count_; }
  bool active(int v) const { return active_[v] != 0; }
  const Tri& face(int f) const { return cur_[f]; }
  bool alive(int f) const { return alive_[f] != 0; }
  int num_faces() const { return static_cast<int>(cur_.size()); }
  const Collapse& next() const { return seq_[undone_ - 1]; }

  /// Undoes the last collapse not yet undone; returns the faces now around its removed vertex.
  std::vector<int> undo() {
    const int i = --undone_;
    const Collapse& c = seq_[i];
    std::vector<int> faces;
    for (size_t j = offsets_[i]; j < offsets_[i + 1]; ++j) {
      const auto [f, slot] = changes_[j];
      if (slot < 0)
        alive_[f] = 1;
      else
        cur_[f][slot] = c.removed;
      faces.push_back(f);
    }
    active_[c.removed] = 1;
    ++active_count_;
    return faces;
  }

 private:
  std::vector<Collapse> seq_;
  std::vector<Tri> cur_;
  std::vector<char> alive_, active_;
  std::vector<std::pair<int, int>> changes_;  // (face, slot of the removed vertex or -1: face died)
  std::vector<size_t> offsets_;
  int undone_ = 0, active_count_ = 0;
};

inline Vec3 row(const Points& X, int i) { return Vec3(X(i, 0), X(i, 1), X(i, 2)); }

inline Tri face_of(const Faces& F, int f) { return {F(f, 0), F(f, 1), F(f, 2)}; }

// The normal n of face t such that det_t = p . n when its vertex v is at p.
inline Vec3 normal_opposite(const Tri& t, int v, const Points& X) {
  const int s = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
  return row(X, t[(s + 1) % 3]).cross(row(X, t[(s + 2) % 3]));
}

// Face t positively oriented in X by the exact predicate (on the stored, normalised points).
inline bool positive(const Tri& t, const Points& X) {
  return orientation_sign(X.row(t[0]).data(), X.row(t[1]).data(), X.row(t[2]).data()) > 0;
}

double min_det(const std::vector<Vec3>& n, const Vec3& p) {
  double d = HUGE_VAL;
  for (const Vec3& nf : n) d = std::min(d, nf.dot(p));
  return d;
}

// Moves the unit vector p (strictly inside the kernel: every n_f . p > 0) by damped Newton steps
// in its tangent plane towards the maximum of
//    g(p) = sum_f log(n_f . p) - m log |p| + pull (t . p) / |p|,
// i.e. the sum of log det_f of the normalised point (whose maximum is the analytic centre of the
// kernel) plus a pull towards the target t (pull = 0: pure centring); stays strictly inside.
Vec3 centre_in_kernel(const std::vector<Vec3>& n, Vec3 p, int iterations, const Vec3& t, double pull) {
  const double m = static_cast<double>(n.size());
  auto value = [&](const Vec3& q) {
    const double len = q.norm();
    double g = -m * std::log(len) + pull * t.dot(q) / len;
    for (const Vec3& nf : n) {
      const double d = nf.dot(q);
      if (!(d > 0)) return -HUGE_VAL;
      g += std::log(d);
    }
    return g;
  };
  double g0 = value(p);
  for (int it = 0; it < iterations; ++it) {
    const Vec3 u = p.unitOrthogonal(), w = p.cross(u);
    // Gradient and (negated) Hessian of g on the plane p + a u + b w at a = b = 0.
    Eigen::Vector2d grad = pull * Eigen::Vector2d(t.dot(u), t.dot(w));
    Eigen::Matrix2d H = (m + std::max(0.0, pull * t.dot(p))) * Eigen::Matrix2d::Identity();
    for (const Vec3& nf : n) {
      const double d = nf.dot(p);
      const Eigen::Vector2d gf(nf.dot(u) / d, nf.dot(w) / d);
      grad += gf;
      H += gf * gf.transpose();
    }
    const Eigen::Vector2d s = H.ldlt().solve(grad);
    if (!(s.norm() > 1e-10)) break;
    double step = 1;
    bool moved = false;
    for (int k = 0; k < 30; ++k, step *= 0.5) {
      const Vec3 q = (p + step * (s[0] * u + s[1] * w)).normalized();
      const double g = value(q);
      if (g > g0) {
        p = q;
        g0 = g;
        moved = true;
        break;
      }
    }
    if (!moved) break;
  }
  return p;
}

// Places the re-inserted vertex c.removed (its faces: faces) inside the kernel of its ring and
// centres it there; returns false if no valid position was found (only possible when the map
// around c.kept was not valid).
bool place_vertex(const ProgressiveMesh& pm, const Collapse& c, const std::vector<int>& faces, const Vec3& t,
                  double pull, Points& P) {
  const int r = c.removed;
  std::vector<Vec3> n;
  n.reserve(faces.size());
  for (const int f : faces) n.push_back(normal_opposite(pm.face(f), r, P));
  const Vec3 pk = row(P, c.kept);
  // Candidate 1: the normalised sum of the unit face normals (the centre of a regular ring).
  Vec3 sum = Vec3::Zero();
  for (const Vec3& nf : n) sum += nf.normalized();
  Vec3 p = sum.normalized();
  if (!(min_det(n, p) > 0)) {
    // Candidate 2: next to k, into the wedge where the two re-created faces (the ones holding
    // both r and k) are positive; the others copy k's valid faces for a small enough step.
    Vec3 d = Vec3::Zero();
    for (size_t j = 0; j < faces.size(); ++j) {
      const auto& t = pm.face(faces[j]);
      if (t[0] == c.kept || t[1] == c.kept || t[2] == c.kept) d += n[j].normalized();
    }
    d -= d.dot(pk) * pk;
    if (!(d.norm() > 0)) return false;
    d.normalize();
    double delta = 0.25;
    bool found = false;
    for (int k = 0; k < 80 && !found; ++k, delta *= 0.5) {
      p = (pk + delta * d).normalized();
      found = min_det(n, p) > 0;
    }
    if (!found) return false;
  }
  p = centre_in_kernel(n, p, 8, t, pull);
  P.row(r) = p.transpose();
  return std::all_of(faces.begin(), faces.end(), [&](int f) { return positive(pm.face(f), P); });
}

// The active part of the progressive mesh as a compact mesh: faces, and the active vertices.
void compact_level(const ProgressiveMesh& pm, int n, Faces& F, std::vector<int>& vertices) {
  std::vector<int> index(static_cast<size_t>(n), -1);
  vertices.clear();
  for (int v = 0; v < n; ++v)
    if (pm.active(v)) {
      index[v] = static_cast<int>(vertices.size());
      vertices.push_back(v);
    }
  int count = 0;
  for (int f = 0; f < pm.num_faces(); ++f) count += pm.alive(f) ? 1 : 0;
  F.resize(count, 3);
  int row_i = 0;
  for (int f = 0; f < pm.num_faces(); ++f) {
    if (!pm.alive(f)) continue;
    for (int k = 0; k < 3; ++k) F(row_i, k) = index[pm.face(f)[k]];
    ++row_i;
  }
}

// Gauss-Seidel centring: each listed vertex (indices of the compact level mesh F, whose
// vertex-face lists are vf) moves towards the analytic centre of the kernel of its ring
// (centre_in_kernel); a move that the exact predicate does not confirm is undone, so the map
// stays valid.
void centring_sweeps(const Faces& F, const VertexFaces& vf, const std::vector<int>& movable,
                     int sweeps, const Points& target, double pull, Points& X) {
  std::vector<Vec3> normals;
  for (int sweep = 0; sweep < sweeps; ++sweep)
    for (const int v : movable) {
      const int* begin = vf.idx.data() + vf.ptr[v];
      const int* end = vf.idx.data() + vf.ptr[v + 1];
      normals.clear();
      for (const int* f = begin; f != end; ++f) normals.push_back(normal_opposite(face_of(F, *f), v, X));
      const Vec3 old = row(X, v);
      if (!(min_det(normals, old) > 0)) continue;
      X.row(v) = centre_in_kernel(normals, old, 3, row(target, v), pull).transpose();
      if (!std::all_of(begin, end, [&](int f) { return positive(face_of(F, f), X); })) X.row(v) = old.transpose();
    }
}

// Up to `sweeps` centring passes without target pull over the vertices of the faces whose scaled
// det (x |F| / (8 pi)) is below bound, recomputed before each pass; stops when there is none.
// Returns the number of such faces left.
int repair_thin_faces(const Faces& F, const VertexFaces& vf, double bound, int sweeps,
                      const Points& target, Points& X) {
  const double scale = static_cast<double>(F.rows()) / (8 * M_PI);
  std::vector<char> mark(static_cast<size_t>(X.rows()));
  std::vector<int> movable;
  int thin = 0;
  for (int sweep = 0;; ++sweep) {
    std::fill(mark.begin(), mark.end(), 0);
    thin = 0;
    for (int f = 0; f < F.rows(); ++f) {
      if (scale * det3(X.row(F(f, 0)).data(), X.row(F(f, 1)).data(), X.row(F(f, 2)).data()) < bound) {
        ++thin;
        for (int k = 0; k < 3; ++k) mark[F(f, k)] = 1;
      }
    }
    if (thin == 0 || sweep == sweeps) break;
    movable.clear();
    for (int v = 0; v < X.rows(); ++v)
      if (mark[v]) movable.push_back(v);
    centring_sweeps(F, vf, movable, 1, target, 0.0, X);
  }
  return thin;
}

// min_f det_f x |F| / (8 pi) (the scaled det eq. 10 bounds) and objective eq. 8 of a level map,
// for SM_MULTILEVEL_DEBUG.
void print_level(const char* what, const Faces& F, const Points& X, const Points& target) {
  double md = HUGE_VAL, f = 0;
  for (int i = 0; i < F.rows(); ++i)
    md = std::min(md, det3(X.row(F(i, 0)).data(), X.row(F(i, 1)).data(), X.row(F(i, 2)).data()));
  for (int i = 0; i < X.rows(); ++i) f += 1 - X.row(i).dot(target.row(i));
  std::fprintf(stderr, "multilevel: %-14s |V| %7d  min scaled det %.3e  objective %.6f\n", what,
               static_cast<int>(X.rows()), md * static_cast<double>(F.rows()) / (8 * M_PI), f);
}

Points gather(const Points& X, const std::vector<int>& rows) {
  Points out(static_cast<Eigen::Index>(rows.size()), 3);
  for (size_t i = 0; i < rows.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = X.row(rows[i]);
  return out;
}

// Solves one level from start; returns the certified result or throws std::runtime_error.
Points solve_level(Backend& backend, const Faces& F, const Points& target, const Points& start, double eps_fraction,
                   double tolerance, int max_iterations, int& iterations, std::string& status,
                   const MultilevelOptions& options, const Points& rest) {
  SphereProblem problem(F, target, eps_fraction);
  if (options.objective == ObjectiveKind::Distortion) problem.set_distortion_objective(rest, options.objective_lambda);
  SolverOptions so;
  so.tolerance = tolerance;
  so.max_iterations = max_iterations;
  so.keep_trace = false;
  const SolverSummary s = backend.solve(problem, start, so);
  iterations += s.iterations;
  status = to_string(s.status);
  if (s.end_state == EndState::Invalid || !s.certificate.valid)
    throw std::runtime_error("the level solve (" + std::to_string(start.rows()) + " vertices) ended invalid: " +
                             s.message);
  return s.X;
}

}  // namespace

InitResult multilevel_init(const TriMesh& mesh, const Points& target, const MultilevelOptions& options) {
  const auto t0 = Clock::now();
  const int n = mesh.num_vertices();
  if (target.rows() != n || target.cols() != 3)
    throw std::invalid_argument("multilevel_init: target has " + std::to_string(target.rows()) +
                                " rows but the mesh has " + std::to_string(n) + " vertices");
  if (options.coarse_vertices < 4) throw std::invalid_argument("multilevel_init: coarse_vertices must be >= 4");
  if (!(options.level_eps_factor >= 1)) throw std::invalid_argument("multilevel_init: level_eps_factor must be >= 1");
  if (options.centring_sweeps < 0) throw std::invalid_argument("multilevel_init: centring_sweeps must be >= 0");
  if (options.repair_sweeps < 0) throw std::invalid_argument("multilevel_init: repair_sweeps must be >= 0");
  if (!(options.repair_factor > 0)) throw std::invalid_argument("multilevel_init: repair_factor must be > 0");
  if (!(options.level_ratio > 1)) throw std::invalid_argument("multilevel_init: level_ratio must be > 1");
  auto backend = create_backend(options.backend);
  if (!backend) throw std::invalid_argument("multilevel_init: back-end '" + options.backend + "' is not compiled in");

  auto fallback = [&](const std::string& why) {
    InitResult r = initial_map(mesh, target, InitMethod::Auto, options.coarse_init);
    r.message = "multilevel: " + why + "; " + r.message;
    r.time_s = seconds_since(t0);
    return r;
  };
  int first_target = options.coarse_vertices;
  if (n <= 2 * options.coarse_vertices) {  // small: the auto start, unless it is unusable
    InitResult a = fallback("the mesh has at most 2 x coarse_vertices, auto start used");
    if (a.success && min_floating_point_det(mesh.F, a.X) > 0) return a;
    first_target = std::max(4, n / 4);
  }

  // A coarse mesh of coarse_vertices, or, when its start is unusable or a vertex cannot be
  // re-inserted (a long tube: every Tutte or conformal map crowds its far end below double
  // precision, at 1000 vertices as at 5000), a coarser one: x 1/4 down to a few vertices, where any
  // start is well conditioned and the level solves spread the map as it is refined.
  const bool debug = std::getenv("SM_MULTILEVEL_DEBUG") != nullptr;
  std::ostringstream msg;
  int iterations = 0;
  Points P = Points::Zero(n, 3);
  std::string failures;
  bool refined = false;
  for (int coarse_target = first_target; !refined; coarse_target = std::max(4, coarse_target / 4)) {
    DecimateOptions dopt;
    dopt.target_vertices = coarse_target;
    int relaxations = 0;
    ProgressiveMesh pm(mesh, collapse_sequence(mesh, dopt, &relaxations));
    msg.str("");
    msg << "multilevel: ";
    iterations = 0;
    Faces F;
    std::vector<int> verts;
    int coarse_size = 0;
    try {
      // Coarsest level: auto start, solved to coarse_tolerance.
      compact_level(pm, n, F, verts);
      coarse_size = static_cast<int>(verts.size());
      TriMesh coarse;
      coarse.F = F;
      coarse.V = gather(mesh.V, verts);
      const Points coarse_target_points = gather(target, verts);
      InitOptions io = options.coarse_init;
      const InitResult ci = initial_map(coarse, coarse_target_points, InitMethod::Auto, io);
      if (!ci.success) throw std::runtime_error("the coarse mesh's start is not valid (" + ci.message + ")");
      std::string status;
      const double level_eps = options.eps_fraction * options.level_eps_factor;
      const Points Xc = solve_level(*backend, F, coarse_target_points, ci.X, level_eps, options.coarse_tolerance,
                                    options.coarse_max_iterations, iterations, status, options, coarse.V);
      for (size_t i = 0; i < verts.size(); ++i) P.row(verts[i]) = Xc.row(static_cast<Eigen::Index>(i));
      if (debug) print_level("coarse solved", F, Xc, coarse_target_points);
      msg << verts.size() << " V (" << to_string(ci.method) << " start, " << options.backend << " " << status << ")";

      // Finer levels.
      int inserted = 0;
      std::vector<char> touched(static_cast<size_t>(n), 0);
      while (pm.steps_left() > 0) {
        const int goal = std::min(n, static_cast<int>(std::ceil(pm.active_count() * options.level_ratio)));
        std::fill(touched.begin(), touched.end(), 0);
        while (pm.active_count() < goal && pm.steps_left() > 0) {
          const Collapse c = pm.next();
          const std::vector<int> faces = pm.undo();
          const double pull = options.target_pull * pm.active_count() / (4 * M_PI);
          if (!place_vertex(pm, c, faces, row(target, c.removed), pull, P))
            throw std::runtime_error("vertex " + std::to_string(c.removed) + " could not be re-inserted validly");
          touched[c.removed] = touched[c.kept] = 1;
          ++inserted;
        }
        compact_level(pm, n, F, verts);
        Points Xl = gather(P, verts);
        std::vector<int> movable;
        for (size_t i = 0; i < verts.size(); ++i)
          if (touched[verts[i]]) movable.push_back(static_cast<int>(i));
        const Points level_target = gather(target, verts);
        if (debug) print_level("inserted", F, Xl, level_target);
        const VertexFaces vf = vertex_faces(F, static_cast<int>(verts.size()));
        centring_sweeps(F, vf, movable, options.centring_sweeps, level_target,
                        options.target_pull * static_cast<double>(verts.size()) / (4 * M_PI), Xl);
        if (debug) print_level("swept", F, Xl, level_target);
        if (options.repair_sweeps > 0) {
          const double bound = options.repair_factor * (pm.steps_left() > 0 ? level_eps : options.eps_fraction);
          const int left = repair_thin_faces(F, vf, bound, options.repair_sweeps, level_target, Xl);
          if (debug) {
            std::fprintf(stderr, "multilevel: %d faces left below %.3g after the repair sweeps\n", left, bound);
            print_level("repaired", F, Xl, level_target);
          }
        }
        if (pm.steps_left() > 0) {  // the input mesh itself is left to the caller's back-end
          Xl = solve_level(*backend, F, level_target, Xl, level_eps, options.level_tolerance,
                           options.level_max_iterations, iterations, status, options, gather(mesh.V, verts));
          if (debug) print_level("solved", F, Xl, level_target);
        }
        for (size_t i = 0; i < verts.size(); ++i) P.row(verts[i]) = Xl.row(static_cast<Eigen::Index>(i));
        if (pm.steps_left() > 0) msg << " -> " << verts.size() << " V (" << status << ")";
      }
      msg << " -> " << n << " V (" << inserted << " vertices re-inserted";
      if (relaxations > 0) msg << ", decimation guards relaxed " << relaxations << "x";
      msg << ")";
      refined = true;
    } catch (const std::runtime_error& e) {
      failures += (failures.empty() ? "" : "; ") + std::string("from ") + std::to_string(coarse_size) + " V: " + e.what();
      if (debug) std::fprintf(stderr, "multilevel: from %d vertices: %s\n", coarse_size, e.what());
      // no coarser mesh to try: the decimation stopped above the target, or the target is minimal
      if (coarse_target <= 4 || coarse_size > coarse_target * 2) return fallback(failures);
    }
  }
  if (!failures.empty()) msg << " (coarser start after: " << failures << ")";

  InitResult res;
  res.method = InitMethod::Multilevel;
  res.X = std::move(P);
  res.certificate = certify_sphere_map(mesh.F, res.X);
  res.success = res.certificate.valid;
  res.iterations = iterations;
  res.message = msg.str();
  if (!res.success) return fallback("the refined map failed its certificate");
  res.time_s = seconds_since(t0);
  return res;
}

double min_floating_point_det(const Faces& F, const Points& X, int* nonpositive) {
  double mn = std::numeric_limits<double>::infinity();
  int np = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = X.row(F(f, 0)), b = X.row(F(f, 1)), c = X.row(F(f, 2));
    const double d = a.dot(b.cross(c));
    mn = std::min(mn, d);
    np += d <= 0;
  }
  if (nonpositive) *nonpositive = np;
  return mn;
}

}  // namespace sm
