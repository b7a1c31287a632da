// Initial spherical maps (paper Section 3.2): laplace, tutte, barycentric and auto. See
// init_maps.hpp for the contract; the choices made in each construction are documented at the
// top of its function below.
#include "init_maps.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <cstdio>
#include <Eigen/IterativeLinearSolvers>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace sm {

const char* to_string(InitMethod m) {
  switch (m) {
    case InitMethod::Auto: return "auto";
    case InitMethod::Laplace: return "laplace";
    case InitMethod::Barycentric: return "barycentric";
    case InitMethod::Tutte: return "tutte";
  }
  return "unknown";
}

InitMethod parse_init_method(const std::string& s) {
  if (s == "auto") return InitMethod::Auto;
  if (s == "laplace") return InitMethod::Laplace;
  if (s == "barycentric") return InitMethod::Barycentric;
  if (s == "tutte") return InitMethod::Tutte;
  throw std::invalid_argument("unknown initial map method '" + s +
                              "' (expected auto, laplace, barycentric or tutte)");
}

namespace {

using Clock = std::chrono::steady_clock;
using Vec3 = Eigen::Vector3d;
using cplx = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
bool dbg_env(const char* name);
#define DBG_T(label) do { if (dbg_env("SM_DBG")) std::fprintf(stderr, "  [%s] %.4f\n", label, seconds_since(t0)); } while (0)

void check_inputs(const TriMesh& mesh, const Points& target, const char* who) {
  const Eigen::Index n = mesh.V.rows();
  if (target.rows() != n)
    throw std::invalid_argument(std::string(who) + ": target has " + std::to_string(target.rows()) +
                                " rows but the mesh has " + std::to_string(n) + " vertices");
  if (mesh.F.rows() == 0) throw std::invalid_argument(std::string(who) + ": the mesh has no faces");
  if (mesh.F.size() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= n))
    throw std::invalid_argument(std::string(who) + ": a face index is outside [0, #V)");
}

inline Vec3 row(const Points& X, int i) { return Vec3(X(i, 0), X(i, 1), X(i, 2)); }

inline double det3v(const double* a, const double* b, const double* c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) +
         a[2] * (b[0] * c[1] - b[1] * c[0]);
}

// ---------------------------------------------------------------------------------------------
// Cheap floating-point validity check: folds (det <= 0), min det, and the cover (sum of signed
// spherical areas / 4 pi, Van Oosterom-Strackee; the points are assumed unit).
struct FastCheck {
  int folds = 0;
  double min_det = std::numeric_limits<double>::infinity();
  int min_det_face = -1;
  double cover = 0;
  bool finite = true;
  bool valid() const { return finite && folds == 0 && std::abs(cover - 1.0) < 1e-6; }
};

double cover_of(const Faces& F, const Points& X) {
  const double* x = X.data();
  double sum = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const double* a = x + 3 * F(f, 0);
    const double* b = x + 3 * F(f, 1);
    const double* c = x + 3 * F(f, 2);
    const double d = det3v(a, b, c);
    const double den = 1.0 + (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) + (b[0] * c[0] + b[1] * c[1] + b[2] * c[2]) +
                       (c[0] * a[0] + c[1] * a[1] + c[2] * a[2]);
    sum += 2.0 * std::atan2(d, den);
  }
  return sum / (4.0 * kPi);
}

FastCheck fast_check(const Faces& F, const Points& X) {
  FastCheck r;
  if (!X.allFinite()) {
    r.finite = false;
    r.folds = static_cast<int>(F.rows());
    return r;
  }
  const double* x = X.data();
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const double d = det3v(x + 3 * F(f, 0), x + 3 * F(f, 1), x + 3 * F(f, 2));
    if (!(d > 0)) ++r.folds;
    if (d < r.min_det) r.min_det = d, r.min_det_face = static_cast<int>(f);
  }
  if (r.folds == 0) r.cover = cover_of(F, X);
  return r;
}

bool dbg_env(const char* name) { const char* v = std::getenv(name); return v && *v == '1'; }

std::string fmt(double v, int prec = 3) {
  std::ostringstream s;
  s.precision(prec);
  s << v;
  return s.str();
}

// ---------------------------------------------------------------------------------------------
// Connectivity helpers (the mesh is closed, manifold, consistently ccw-oriented).
struct Conn {
  const Faces& F;
  int n;
  VertexFaces vf;  // faces around each vertex
  VertexFaces nb;  // neighbours of each vertex

  Conn(const Faces& F_, int n_) : F(F_), n(n_), vf(vertex_faces(F_, n_)), nb(vertex_neighbours(F_, n_)) {}

  int degree(int v) const { return nb.ptr[v + 1] - nb.ptr[v]; }
  int corner(int f, int v) const { return F(f, 0) == v ? 0 : (F(f, 1) == v ? 1 : 2); }
  // The face containing the halfedge v -> w, or -1.
  int face_with_halfedge(int v, int w) const {
    for (int k = vf.ptr[v]; k < vf.ptr[v + 1]; ++k) {
      const int f = vf.idx[k];
      const int c = corner(f, v);
      if (F(f, (c + 1) % 3) == w) return f;
    }
    return -1;
  }
  // For face f = (v, x, y) (rotated so v is first): x and y.
  int next_of(int f, int v) const { return F(f, (corner(f, v) + 1) % 3); }
  int prev_of(int f, int v) const { return F(f, (corner(f, v) + 2) % 3); }
  // The face following f counter-clockwise (seen from outside) around v: f = (v, x, y) -> the
  // face (v, y, z).
  int next_face_ccw(int f, int v) const { return face_with_halfedge(v, prev_of(f, v)); }
  // The link of v as a cycle, counter-clockwise seen from outside: for each face (v, a, b) the
  // link goes a -> b.
  std::vector<int> link_chain(int v) const {
    std::vector<int> chain;
    const int f0 = vf.idx[vf.ptr[v]];
    int f = f0;
    const int guard = vf.ptr[v + 1] - vf.ptr[v];
    for (int it = 0; it <= guard; ++it) {
      chain.push_back(next_of(f, v));
      f = next_face_ccw(f, v);
      if (f == f0 || f < 0) break;
    }
    return chain;
  }
  bool adjacent(int a, int b) const {
    for (int k = nb.ptr[a]; k < nb.ptr[a + 1]; ++k)
      if (nb.idx[k] == b) return true;
    return false;
  }
  // BFS distances from the sources (excluded vertices are never entered); -1 = unreached.
  std::vector<int> bfs(const std::vector<int>& sources, const std::vector<char>* excluded = nullptr) const {
    std::vector<int> d(n, -1), q;
    q.reserve(n);
    for (int s : sources)
      if (d[s] < 0) d[s] = 0, q.push_back(s);
    for (size_t h = 0; h < q.size(); ++h) {
      const int v = q[h];
      for (int k = nb.ptr[v]; k < nb.ptr[v + 1]; ++k) {
        const int w = nb.idx[k];
        if (d[w] >= 0 || (excluded && (*excluded)[w])) continue;
        d[w] = d[v] + 1;
        q.push_back(w);
      }
    }
    return d;
  }
};

// Per-vertex area weights (one third of the 3D areas of the faces around each vertex).
Eigen::VectorXd vertex_areas(const TriMesh& mesh) {
  const Eigen::VectorXd fa = face_areas(mesh.V, mesh.F);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(mesh.V.rows());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) a[mesh.F(f, k)] += fa[f] / 3.0;
  double total = a.sum();
  if (!(total > 0) || !std::isfinite(total)) a.setOnes();  // degenerate geometry: uniform weights
  return a;
}

// Solves A X = B for the symmetric positive definite A (a Dirichlet graph Laplacian).
bool solve_spd(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& X, int* iterations) {
  if (A.rows() == 0) {
    X.resize(0, B.cols());
    return true;
  }
  if (dbg_env("SM_CG")) {
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
    cg.setTolerance(1e-14);
    cg.setMaxIterations(20000);
    cg.compute(A);
    X.resize(B.rows(), B.cols());
    int its = 0;
    for (Eigen::Index c = 0; c < B.cols(); ++c) {
      X.col(c) = cg.solve(B.col(c));
      its += static_cast<int>(cg.iterations());
    }
    if (iterations) *iterations = its;
    return X.allFinite();
  }
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  if (ldlt.info() != Eigen::Success) return false;
  X = ldlt.solve(B);
  if (iterations) *iterations = 0;
  return ldlt.info() == Eigen::Success && X.allFinite();
}

// Certifies X into res; if rotating onto the target broke validity of a map that was valid
// before, keeps the unrotated map (validity matters more than the alignment) and says so.
void finish_rotated(InitResult& res, const Faces& F, Points X, const Points& target) {
  Points rotated = X;
  rotate_onto(rotated, target);
  Certificate c = certify_sphere_map(F, rotated);
  if (!c.valid) {
    Certificate c0 = certify_sphere_map(F, X);
    if (c0.valid) {
      res.X = std::move(X);
      res.certificate = c0;
      res.message += "; rotation onto the target made it invalid in floating point, kept unrotated";
      return;
    }
  }
  res.X = std::move(rotated);
  res.certificate = c;
}

void describe_failure(InitResult& res) {
  const Certificate& c = res.certificate;
  std::ostringstream s;
  s << "; certificate: INVALID (flipped " << c.flipped_faces << ", degenerate " << c.degenerate_faces
    << ", cover " << c.cover << ", min det " << c.min_det << ")";
  res.message += s.str();
}

// ---------------------------------------------------------------------------------------------
// Moebius transformations of the sphere, in the stereographic coordinate w of
//   X(w) = (2 Re w, 2 Im w, 1 - |w|^2) / (1 + |w|^2)   (w = 0: north pole, w = inf: south pole),
// which is orientation preserving seen from outside. M = [[a, b], [c, d]], w -> (a w + b)/(c w + d).
struct Mob {
  cplx a{1, 0}, b{0, 0}, c{0, 0}, d{1, 0};
  Mob operator*(const Mob& o) const {  // (this o o)(w) = this(o(w))
    Mob r;
    r.a = a * o.a + b * o.c;
    r.b = a * o.b + b * o.d;
    r.c = c * o.a + d * o.c;
    r.d = c * o.b + d * o.d;
    return r;
  }
  void normalize() {  // det = 1
    const cplx det = a * d - b * c;
    const cplx s = std::sqrt(det);
    if (std::abs(s) > 0 && std::isfinite(std::abs(s))) a /= s, b /= s, c /= s, d /= s;
  }
};

// Unit sphere point of w (w may be huge; inf handled by the caller).
inline void sphere_of(cplx w, double* out) {
  const double rho = std::abs(w);
  if (!(rho <= 1.0)) {
    if (!std::isfinite(rho)) {
      out[0] = 0, out[1] = 0, out[2] = -1;
      return;
    }
    const double t = 1.0 / rho;  // |w| > 1: divide by |w|^2 first
    const double den = 1.0 + t * t;
    out[0] = 2.0 * (w.real() * t) * t / den;
    out[1] = 2.0 * (w.imag() * t) * t / den;
    out[2] = (t * t - 1.0) / den;
    return;
  }
  const double r2 = rho * rho, den = 1.0 + r2;
  out[0] = 2.0 * w.real() / den;
  out[1] = 2.0 * w.imag() / den;
  out[2] = (1.0 - r2) / den;
}

// The rotation of the sphere taking the unit vector u to the north pole, as an SU(2) Moebius map.
Mob rotation_to_north(const Vec3& u) {
  // w -> (A w - B) / (conj(B) w + A) with A = sqrt((1+uz)/2) real, B = q A (q the coordinate of u).
  const double uz = std::clamp(u.z(), -1.0, 1.0);
  const double A = std::sqrt(std::max(0.0, (1.0 + uz) / 2.0));
  const double Bm = std::sqrt(std::max(0.0, (1.0 - uz) / 2.0));
  const double h = std::hypot(u.x(), u.y());
  const cplx dir = h > 0 ? cplx(u.x() / h, u.y() / h) : cplx(1, 0);
  const cplx B = Bm * dir;
  Mob m;
  m.a = A, m.b = -B, m.c = std::conj(B), m.d = A;
  return m;
}

Mob inverse_rotation(const Mob& r) {  // SU(2): inverse = conjugate transpose
  Mob m;
  m.a = std::conj(r.a), m.b = -r.b, m.c = -r.c, m.d = std::conj(r.d);
  // For [[A, -B], [conj B, A]] the inverse is [[A, B], [-conj B, A]] (A real).
  return m;
}

// Hyperbolic Moebius map with fixed points +-u that sends the ball point t*u to the centre
// (the sphere automorphism x -> ((1-|a|^2)(x-a) - |x-a|^2 a)/|x-a|^2 with a = t u): points near u
// spread out. In the frame where u is the north pole it is w -> lambda w, lambda = (1+t)/(1-t)
// = e^d.
Mob centering_step(const Vec3& u, double d) {  // d: hyperbolic distance, lambda = e^d
  const Mob R = rotation_to_north(u);
  Mob D;
  D.a = std::exp(0.5 * d), D.d = std::exp(-0.5 * d);
  return inverse_rotation(R) * (D * R);
}

// X = sphere(M(z_i)); z_inf marks the vertex at w = infinity.
void apply_mobius(const Mob& M, const std::vector<cplx>& z, int z_inf, Points& X) {
  double* x = X.data();
  const int n = static_cast<int>(z.size());
  for (int i = 0; i < n; ++i) {
    cplx w;
    if (i == z_inf) {
      if (std::abs(M.c) == 0) {
        x[3 * i] = 0, x[3 * i + 1] = 0, x[3 * i + 2] = -1;
        continue;
      }
      w = M.a / M.c;
    } else {
      const cplx den = M.c * z[i] + M.d;
      if (std::abs(den) == 0) {
        x[3 * i] = 0, x[3 * i + 1] = 0, x[3 * i + 2] = -1;
        continue;
      }
      w = (M.a * z[i] + M.b) / den;
    }
    sphere_of(w, x + 3 * i);
  }
}

Vec3 weighted_centroid(const Points& X, const Eigen::VectorXd& w) {
  Vec3 c = Vec3::Zero();
  for (Eigen::Index i = 0; i < X.rows(); ++i) c += w[i] * row(X, static_cast<int>(i));
  return c / w.sum();
}

}  // namespace

// =============================================================================================
void rotate_onto(Points& X, const Points& target) {
  if (X.rows() != target.rows())
    throw std::invalid_argument("rotate_onto: X has " + std::to_string(X.rows()) + " rows, target " +
                                std::to_string(target.rows()));
  if (X.rows() == 0 || !X.allFinite() || !target.allFinite()) return;
  const Eigen::Matrix3d H = X.transpose() * target;  // sum_i x_i t_i^T
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((V * U.transpose()).determinant() < 0) D(2, 2) = -1;
  const Eigen::Matrix3d R = V * D * U.transpose();  // R x_i ~ t_i
  X = (X * R.transpose()).eval();
}

// =============================================================================================
// laplace: start at the target (eq. 7); Jacobi iteration v_i <- normalize(sum_{k at i} a_k c_k)
// with a_k, c_k area and centroid of the current chord triangle (computed in the same pass that
// counts the folds of the current iterate). The floating-point test (no det <= 0, cover 1) is
// made each iteration; after the first valid iterate, laplace_extra_iterations more steps are
// made and the valid iterate with the largest min det is kept; it is then certified exactly.
// Stops with success = false at the cap (laplace_max_iterations, and a work budget of
// kLaplaceWorkBudget face-steps), when the fold count has not improved for
// laplace_stall_iterations, or when the points collapse (|mean| > 0.9).
InitResult laplace_init(const TriMesh& mesh, const Points& target, const InitOptions& options) {
  const auto t0 = Clock::now();
  check_inputs(mesh, target, "laplace_init");
  constexpr double kLaplaceWorkBudget = 4e8;  // face-steps (~1-3 s)
  const Faces& F = mesh.F;
  const int n = mesh.num_vertices();
  const int nf = mesh.num_faces();
  InitResult res;
  res.method = InitMethod::Laplace;

  Points X(n, 3), Xn(n, 3), best;
  for (int i = 0; i < n; ++i) {
    Vec3 p = row(target, i);
    const double l = p.norm();
    if (!(l > 0) || !std::isfinite(l)) p = Vec3(0, 0, 1);
    else p /= l;
    X.row(i) = p.transpose();
  }
  const int max_it = std::max(0, options.laplace_max_iterations);
  const long long budget_it = static_cast<long long>(kLaplaceWorkBudget / std::max(1, nf));
  const int cap = static_cast<int>(std::min<long long>(max_it, std::max<long long>(100, budget_it)));
  const bool budget_limited = cap < max_it;
  const int stall = std::max(1, options.laplace_stall_iterations);
  const int extra = std::max(0, options.laplace_extra_iterations);

  int best_folds = std::numeric_limits<int>::max(), best_folds_it = 0;
  int first_valid = -1, best_it = -1;
  double best_min_det = -std::numeric_limits<double>::infinity();
  int it = 0;
  int folds = 0;
  std::string stop;
  for (;; ++it) {
    // One pass: folds of X and the accumulation of a_k c_k for the next iterate.
    const double* x = X.data();
    double* acc = Xn.data();
    std::fill(acc, acc + 3 * static_cast<size_t>(n), 0.0);
    folds = 0;
    double min_det = std::numeric_limits<double>::infinity();
    for (int f = 0; f < nf; ++f) {
      const int ia = F(f, 0), ib = F(f, 1), ic = F(f, 2);
      const double *a = x + 3 * ia, *b = x + 3 * ib, *c = x + 3 * ic;
      const double d = det3v(a, b, c);
      if (!(d > 0)) ++folds;
      min_det = std::min(min_det, d);
      const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
      const double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
      const double area2 = std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);  // 2 a_k
      const double w[3] = {area2 * (a[0] + b[0] + c[0]), area2 * (a[1] + b[1] + c[1]), area2 * (a[2] + b[2] + c[2])};
      for (int k = 0; k < 3; ++k) acc[3 * ia + k] += w[k], acc[3 * ib + k] += w[k], acc[3 * ic + k] += w[k];
    }
    const bool valid = folds == 0 && std::abs(cover_of(F, X) - 1.0) < 1e-6;  // cover only when unfolded
    if (valid) {
      if (first_valid < 0) first_valid = it;
      if (min_det > best_min_det) best_min_det = min_det, best_it = it, best = X;
      if (it - first_valid >= extra) break;
    }
    if (first_valid < 0) {
      if (folds < best_folds) best_folds = folds, best_folds_it = it;
      else if (it - best_folds_it >= stall) {
        stop = "stalled: the fold count has not improved for " + std::to_string(stall) + " iterations";
        break;
      }
    }
    if (it >= cap) {
      if (first_valid < 0)
        stop = "iteration cap reached (" + std::to_string(cap) +
               (budget_limited ? ", limited by the work budget of " + fmt(kLaplaceWorkBudget, 2) + " face-steps)" : ")");
      break;
    }
    // Next iterate (Jacobi): normalise the accumulated sums; collapse test on the mean.
    double mean[3] = {0, 0, 0};
    double* xn = Xn.data();
    for (int i = 0; i < n; ++i) {
      double* p = xn + 3 * i;
      const double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
      if (l > 0 && std::isfinite(l)) p[0] /= l, p[1] /= l, p[2] /= l;
      else p[0] = x[3 * i], p[1] = x[3 * i + 1], p[2] = x[3 * i + 2];  // all faces degenerate: keep
      mean[0] += p[0], mean[1] += p[1], mean[2] += p[2];
    }
    X.swap(Xn);
    const double mnorm = std::sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]) / n;
    if (first_valid < 0 && mnorm > 0.9) {
      ++it;
      stop = "collapsed: the points gathered into a small cap (|mean| = " + fmt(mnorm) + ")";
      break;
    }
  }
  res.iterations = it;
  if (first_valid < 0) {
    res.X = X;
    res.certificate = certify_sphere_map(F, X);
    res.success = false;
    std::ostringstream s;
    s << "laplace did not unfold: " << stop << "; " << folds << " of " << nf << " faces folded after "
      << it << " iterations (best " << best_folds << " at iteration " << best_folds_it << ")";
    res.message = s.str();
  } else {
    res.X = std::move(best);
    res.certificate = certify_sphere_map(F, res.X);
    res.success = res.certificate.valid;
    std::ostringstream s;
    s << "laplace unfolded after " << first_valid << " iterations; kept iterate " << best_it << " of " << it
      << " (min det " << best_min_det << ")";
    res.message = s.str();
    if (!res.success) describe_failure(res);
  }
  res.time_s = seconds_since(t0);
  return res;
}

// =============================================================================================
// tutte: the removed vertex r is an approximate graph centre (the vertex minimising the larger
// of its BFS distances to the two ends of a double-sweep graph diameter; ties: larger degree),
// so that the embedded disk has no vertex unusually deep. Its link is placed on the unit circle
// by 3D arc length (clockwise along the ccw link, which makes the disk's faces ccw in the plane),
// the interior by mean-value weights (rows with degenerate geometry fall back to uniform weights;
// all weights > 0, so Floater's theorem applies) solved with SparseLU. Inverse stereographic
// projection puts r at the south pole. Balancing: (1) the scale of the plane that makes the
// spherical cap beyond the link circle exactly r's share of the surface area (closed form,
// s = sqrt(A/A_r - 1)); (2) Moebius centering of the area-weighted centroid (weights: 3D vertex
// areas) by the hyperbolic map that sends the centroid to the origin, up to 50 steps, each step
// halved up to 8 times until the map stays valid in floating point and the centroid shrinks.
// Finally rotate_onto(target) and the exact certificate. `iterations` = accepted Moebius steps.
InitResult tutte_init(const TriMesh& mesh, const Points& target, const InitOptions& /*options*/) {
  const auto t0 = Clock::now();
  check_inputs(mesh, target, "tutte_init");
  const Faces& F = mesh.F;
  const int n = mesh.num_vertices();
  InitResult res;
  res.method = InitMethod::Tutte;
  Conn C(F, n);

  // --- removed vertex: approximate graph centre.
  int r = 0;
  {
    std::vector<int> d0 = C.bfs({0});
    const int a = static_cast<int>(std::max_element(d0.begin(), d0.end()) - d0.begin());
    std::vector<int> da = C.bfs({a});
    const int b = static_cast<int>(std::max_element(da.begin(), da.end()) - da.begin());
    std::vector<int> db = C.bfs({b});
    int best = std::numeric_limits<int>::max(), best_deg = -1;
    for (int v = 0; v < n; ++v) {
      const int e = std::max(da[v], db[v]);
      if (e < best || (e == best && C.degree(v) > best_deg)) best = e, best_deg = C.degree(v), r = v;
    }
  }
  DBG_T("conn+centre");
  const std::vector<int> link = C.link_chain(r);
  const int nb_count = static_cast<int>(link.size());

  // --- boundary on the unit circle, clockwise along the ccw link, by 3D arc length.
  std::vector<int> idx(n, -1);  // interior index, or -1 (r) / -2 (boundary)
  std::vector<cplx> z(n, cplx(0, 0));
  {
    std::vector<double> cum(nb_count + 1, 0.0);
    for (int k = 0; k < nb_count; ++k) {
      double l = (row(mesh.V, link[(k + 1) % nb_count]) - row(mesh.V, link[k])).norm();
      if (!(l > 0) || !std::isfinite(l)) l = 0;
      cum[k + 1] = cum[k] + l;
    }
    const double total = cum[nb_count];
    for (int k = 0; k < nb_count; ++k) {
      const double frac = total > 0 ? cum[k] / total : double(k) / nb_count;
      // strictly increasing fractions are needed; fall back to uniform spacing otherwise
      z[link[k]] = std::polar(1.0, -2.0 * kPi * frac);
      idx[link[k]] = -2;
    }
    bool strictly = total > 0;
    for (int k = 0; k < nb_count && strictly; ++k) strictly = cum[k + 1] > cum[k];
    if (!strictly)
      for (int k = 0; k < nb_count; ++k) z[link[k]] = std::polar(1.0, -2.0 * kPi * k / nb_count);
  }
  idx[r] = -1;
  int ni = 0;
  for (int v = 0; v < n; ++v)
    if (idx[v] == -1 && v != r) idx[v] = ni++;
    else if (v == r) idx[v] = -1;
  // (boundary vertices keep -2; r -1)

  // --- uniform (Tutte) weights: sum_j (z_i - z_j) = 0 over the neighbours j of interior i.
  if (ni > 0) {
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(static_cast<size_t>(C.nb.idx.size()) + ni);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(ni, 2);
    for (int v = 0; v < n; ++v) {
      const int ii = idx[v];
      if (ii < 0) continue;
      trip.emplace_back(ii, ii, double(C.degree(v)));
      for (int k = C.nb.ptr[v]; k < C.nb.ptr[v + 1]; ++k) {
        const int j = C.nb.idx[k];
        if (idx[j] >= 0) trip.emplace_back(ii, idx[j], -1.0);
        else rhs(ii, 0) += z[j].real(), rhs(ii, 1) += z[j].imag();  // boundary (r is not adjacent)
      }
    }
    Eigen::SparseMatrix<double> A(ni, ni);
    A.setFromTriplets(trip.begin(), trip.end());
    DBG_T("assemble");
    Eigen::MatrixXd sol;
    if (!solve_spd(A, rhs, sol, nullptr)) {
      res.X = central_projection(mesh, surface_centroid(mesh));
      res.certificate = certify_sphere_map(F, res.X);
      res.success = false;
      res.message = "tutte: the sparse solve failed";
      res.time_s = seconds_since(t0);
      return res;
    }
    for (int v = 0; v < n; ++v)
      if (idx[v] >= 0) z[v] = cplx(sol(idx[v], 0), sol(idx[v], 1));
  }

  DBG_T("solve");
  // --- balancing.
  const Eigen::VectorXd va = vertex_areas(mesh);
  Mob M;
  {
    const double f = va[r] * 3.0 / va.sum() / 3.0;  // r's share ~ its vertex area... use its star:
    double star = 0;
    for (int k = C.vf.ptr[r]; k < C.vf.ptr[r + 1]; ++k) {
      const int g = C.vf.idx[k];
      star += 0.5 * (row(mesh.V, F(g, 1)) - row(mesh.V, F(g, 0))).cross(row(mesh.V, F(g, 2)) - row(mesh.V, F(g, 0))).norm();
    }
    const double fa_total = va.sum() * 1.0;  // = total area (sum of vertex thirds)
    double share = fa_total > 0 ? star / fa_total : f;
    if (!(share > 0) || !(share < 1)) share = 1.0 / n;
    share = std::clamp(share, 1e-12, 0.5);
    const double s = std::sqrt(1.0 / share - 1.0);
    M.a = std::sqrt(s), M.d = 1.0 / std::sqrt(s);
  }
  Points X(n, 3), Xt(n, 3);
  apply_mobius(M, z, r, X);
  FastCheck chk = fast_check(F, X);
  Vec3 cen = weighted_centroid(X, va);
  const FastCheck chk_plane = chk;
  int steps = 0;
  const double kCentreTol = 1e-3;
  for (int it = 0; it < 20 && cen.norm() > kCentreTol; ++it) {
    // Line search along the direction u of the centroid: the distance d of the hyperbolic step
    // that makes the centroid orthogonal to u (g(d) = c(d).u decreases from |c| > 0), bracketed
    // by doubling and found by bisection; only the vertices are moved here.
    const Vec3 u = cen.normalized();
    auto g = [&](double d) {
      Mob Mt = centering_step(u, d) * M;
      Mt.normalize();
      apply_mobius(Mt, z, r, Xt);
      return weighted_centroid(Xt, va).dot(u);
    };
    double lo = 0, hi = 2.0 * std::atanh(std::min(cen.norm(), 0.999));
    while (g(hi) > 0 && hi < 80) lo = hi, hi *= 2;
    for (int k = 0; k < 40 && hi - lo > 1e-6 * hi; ++k) {
      const double mid = 0.5 * (lo + hi);
      (g(mid) > 0 ? lo : hi) = mid;
    }
    bool accepted = false;
    for (int h = 0; h < 10 && !accepted; ++h) {  // shorten the step until it keeps the map valid
      const double d = 0.5 * (lo + hi) / std::pow(2.0, h);
      Mob Mt = centering_step(u, d) * M;
      Mt.normalize();
      apply_mobius(Mt, z, r, Xt);
      const Vec3 cnew = weighted_centroid(Xt, va);
      if (!(cnew.norm() < cen.norm())) continue;
      const FastCheck ct = fast_check(F, Xt);
      const bool keeps = chk.valid() ? ct.valid() : (ct.finite && ct.folds <= chk.folds);
      if (keeps) M = Mt, X.swap(Xt), chk = ct, cen = cnew, accepted = true;
    }
    if (!accepted) break;
    ++steps;
  }
  DBG_T("moebius");
  res.iterations = steps;
  {
    std::ostringstream s;
    s << "tutte: removed vertex " << r << " (degree " << C.degree(r) << "), " << ni << " interior vertices; "
      << steps << " Moebius centering steps, |centroid| " << fmt(cen.norm(), 2) << ", min det " << chk.min_det;
    if (!chk_plane.valid()) s << "; the stereographic map had " << chk_plane.folds << " folds in floating point";
    res.message = s.str();
  }
  finish_rotated(res, F, X, target);
  DBG_T("rotate+certify");
  res.success = res.certificate.valid;
  if (!res.success) describe_failure(res);
  res.time_s = seconds_since(t0);
  return res;
}

// =============================================================================================
// barycentric (after Brechbuhler et al.), a variant that is valid by construction up to the
// final chord test:
//  * poles N, S: the diameter pair (exact O(n^2) for n <= 4000, else 4 double sweeps); S is
//    replaced by the farthest vertex at graph distance >= 3 from N when needed, so that the
//    links are disjoint.
//  * the rest is an annulus bounded by link(N) and link(S). u: uniform-weight harmonic function,
//    0 on link(N), 1 on link(S). phi: uniform-weight harmonic with a 2 pi jump across a BFS
//    shortest path (date line) from link(N) to link(S); on the links phi is spread by 3D arc
//    length, increasing ccw around N (seen from outside) and clockwise around S. Same matrix for
//    both (one Cholesky factorisation): (phi, u) is a Tutte embedding of the annulus in a
//    cylinder.
//  * latitude: the cylinder (phi, s = H u) with H = sqrt(E_phi / E_u) (its conformal height from
//    the two Dirichlet energies), capped at kMaxHeight, goes to the sphere by the inverse Mercator
//    map: cos theta = -tanh(s - sigma), sin theta = 1/cosh(s - sigma), sigma chosen by bisection
//    so that the area-weighted mean of z is 0. Poles to (0, 0, +-1). This keeps near-pole
//    triangles well shaped (a linear theta in u folds thin fans near the poles).
//  * graphs where no pair is at distance >= 3 (tiny meshes such as the octahedron): plain
//    Brechbuhler: theta = pi u with u harmonic over the whole mesh, u(N) = 0, u(S) = 1; phi fixed
//    on link(N) only. The tetrahedron (no non-adjacent pair) falls back to the tutte map.
// Finally rotate_onto(target) and the exact certificate.
namespace {

std::pair<int, int> diameter_pair(const Points& V, const Conn& C) {
  const int n = static_cast<int>(V.rows());
  auto d2 = [&](int i, int j) { return (row(V, i) - row(V, j)).squaredNorm(); };
  int bi = 0, bj = 0;
  double best = -1;
  if (n <= 4000) {
    for (int i = 0; i < n; ++i) {
      const double xi = V(i, 0), yi = V(i, 1), zi = V(i, 2);
      for (int j = i + 1; j < n; ++j) {
        const double dx = V(j, 0) - xi, dy = V(j, 1) - yi, dz = V(j, 2) - zi;
        const double d = dx * dx + dy * dy + dz * dz;
        if (d > best && !C.adjacent(i, j)) best = d, bi = i, bj = j;
      }
    }
    return {bi, bj};
  }
  auto farthest = [&](int from) {
    int arg = -1;
    double m = -1;
    for (int j = 0; j < n; ++j) {
      if (j == from) continue;
      const double d = d2(from, j);
      if (d > m && !C.adjacent(from, j)) m = d, arg = j;
    }
    return arg;
  };
  int a = 0;
  for (int sweep = 0; sweep < 4; ++sweep) {
    const int b = farthest(a);
    if (b < 0) break;
    const double d = d2(a, b);
    if (d > best) best = d, bi = a, bj = b;
    else break;
    a = b;
  }
  return {bi, bj};
}

}  // namespace

InitResult barycentric_init(const TriMesh& mesh, const Points& target, const InitOptions& options) {
  const auto t0 = Clock::now();
  check_inputs(mesh, target, "barycentric_init");
  constexpr double kMaxHeight = 12.0;     // cap of the cylinder height (poles at >= ~5e-3 rad)
  constexpr double kMinPoleAngle = 1e-3;  // bound of the balancing shift
  const Faces& F = mesh.F;
  const int n = mesh.num_vertices();
  const int nf = mesh.num_faces();
  InitResult res;
  res.method = InitMethod::Barycentric;
  Conn C(F, n);

  DBG_T("conn");
  auto [N, S] = diameter_pair(mesh.V, C);
  DBG_T("diameter");
  if (N == S || C.adjacent(N, S)) {  // tetrahedron: every pair adjacent
    InitResult t = tutte_init(mesh, target, options);
    t.method = InitMethod::Barycentric;
    t.message = "barycentric: no non-adjacent vertex pair (tetrahedron-like graph); used the tutte map: " + t.message;
    t.time_s = seconds_since(t0);
    return t;
  }
  std::vector<int> dN = C.bfs({N});
  if (dN[S] < 3) {  // replace S by the farthest vertex at graph distance >= 3
    int best = -1;
    double bd = -1;
    for (int v = 0; v < n; ++v)
      if (dN[v] >= 3) {
        const double d = (row(mesh.V, v) - row(mesh.V, N)).squaredNorm();
        if (d > bd) bd = d, best = v;
      }
    if (best >= 0) S = best;
  }
  const bool annulus = dN[S] >= 3;
  const std::vector<int> linkN = C.link_chain(N), linkS = C.link_chain(S);

  // --- date line p_0 .. p_m (p_0 in link(N), p_m in link(S), or p_0 in both when not annulus).
  std::vector<char> inN(n, 0), inS(n, 0);
  for (int v : linkN) inN[v] = 1;
  for (int v : linkS) inS[v] = 1;
  std::vector<int> path;
  {
    std::vector<char> excl(n, 0);
    excl[N] = excl[S] = 1;
    if (annulus) {
      std::vector<int> par(n, -1), dist(n, -1), q;
      for (int v : linkN) dist[v] = 0, q.push_back(v);
      int hit = -1;
      for (size_t h = 0; h < q.size() && hit < 0; ++h) {
        const int v = q[h];
        for (int k = C.nb.ptr[v]; k < C.nb.ptr[v + 1]; ++k) {
          const int w = C.nb.idx[k];
          if (excl[w] || dist[w] >= 0) continue;
          dist[w] = dist[v] + 1, par[w] = v, q.push_back(w);
          if (inS[w]) {
            hit = w;
            break;
          }
        }
      }
      for (int v = hit; v >= 0; v = par[v]) path.push_back(v);
      std::reverse(path.begin(), path.end());
    } else {
      for (int v : linkN)
        if (inS[v]) {
          path.push_back(v);
          break;
        }
    }
  }
  const int m = static_cast<int>(path.size()) - 1;
  // --- sides: side[3 f + k] = 1 for the corners of path vertices on the right of the date line.
  std::vector<std::uint8_t> side(3 * static_cast<size_t>(nf), 0);
  for (int k = 0; k <= m; ++k) {
    const int v = path[k];
    const int back = k > 0 ? path[k - 1] : N;
    const int fwd = k < m ? path[k + 1] : S;
    const int g0 = C.face_with_halfedge(v, fwd);
    int g = g0;
    bool left = true;
    const int guard = C.vf.ptr[v + 1] - C.vf.ptr[v];
    for (int it = 0; it < guard && g >= 0; ++it) {
      if (!left) side[3 * g + C.corner(g, v)] = 1;
      if (left && C.prev_of(g, v) == back) left = false;
      g = C.next_face_ccw(g, v);
      if (g == g0) break;
    }
  }
  // --- fixed phi on the links (arc length).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> phi(n, nan), u(n, nan);
  auto spread = [&](const std::vector<int>& chain, int start, bool increasing) {
    const int d = static_cast<int>(chain.size());
    int s0 = static_cast<int>(std::find(chain.begin(), chain.end(), start) - chain.begin());
    if (s0 >= d) s0 = 0;
    std::vector<double> cum(d + 1, 0.0);
    for (int k = 0; k < d; ++k) {
      const int a = chain[(s0 + k) % d], b = chain[(s0 + k + 1) % d];
      double l = (row(mesh.V, b) - row(mesh.V, a)).norm();
      cum[k + 1] = cum[k] + (std::isfinite(l) ? l : 0.0);
    }
    bool strictly = cum[d] > 0;
    for (int k = 0; k < d && strictly; ++k) strictly = cum[k + 1] > cum[k];
    for (int k = 0; k < d; ++k) {
      const double frac = strictly ? cum[k] / cum[d] : double(k) / d;
      phi[chain[(s0 + k) % d]] = increasing || k == 0 ? 2 * kPi * frac : 2 * kPi * (1.0 - frac);
    }
  };
  spread(linkN, path.front(), true);
  if (annulus) spread(linkS, path.back(), false);

  // Unknowns: phi on everything but N, S, link(N) (and link(S) when annulus); u likewise for the
  // annulus, or everything but N, S otherwise.
  std::vector<int> pidx(n, -1), uidx(n, -1);
  int np = 0, nu = 0;
  for (int v = 0; v < n; ++v) {
    if (v == N || v == S) continue;
    if (!inN[v] && !(annulus && inS[v])) pidx[v] = np++;
    if (annulus ? pidx[v] >= 0 : true) uidx[v] = nu++;
  }
  // u boundary values.
  if (annulus) {
    for (int v : linkN) u[v] = 0.0;
    for (int v : linkS) u[v] = 1.0;
  } else {
    u[N] = 0.0, u[S] = 1.0;
  }
  // --- assemble (uniform weights, 1/2 per face occurrence of an edge).
  auto assemble_solve = [&](const std::vector<int>& index, int count, bool with_jump, bool skip_poles,
                       std::vector<double>& value, std::vector<double>* second, const std::vector<double>* second_fixed,
                       bool& ok) {
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(static_cast<size_t>(7) * count);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(count, second ? 2 : 1);
    for (int f = 0; f < nf; ++f)
      for (int a = 0; a < 3; ++a) {
        const int i = F(f, a);
        const int ii = index[i];
        if (ii < 0) continue;
        for (int b = 1; b <= 2; ++b) {
          const int bb = (a + b) % 3;
          const int j = F(f, bb);
          if (skip_poles && (j == N || j == S)) continue;
          trip.emplace_back(ii, ii, 0.5);
          const double jump = with_jump ? 2 * kPi * (double(side[3 * f + bb]) - double(side[3 * f + a])) : 0.0;
          rhs(ii, 0) += 0.5 * jump;
          if (index[j] >= 0) trip.emplace_back(ii, index[j], -0.5);
          else {
            rhs(ii, 0) += 0.5 * value[j];
            if (second) rhs(ii, 1) += 0.5 * (*second_fixed)[j];
          }
        }
      }
    ok = true;
    if (count == 0) return;
    Eigen::SparseMatrix<double> A(count, count);
    A.setFromTriplets(trip.begin(), trip.end());
    Eigen::MatrixXd sol;
    if (!solve_spd(A, rhs, sol, nullptr)) {
      ok = false;
      return;
    }
    for (int v = 0; v < n; ++v)
      if (index[v] >= 0) {
        value[v] = sol(index[v], 0);
        if (second) (*second)[v] = sol(index[v], 1);
      }
  };
  DBG_T("setup");
  bool ok = true;
  if (annulus) {
    // One matrix for both: column 0 phi (with jumps), column 1 u. The jump only enters column 0.
    std::vector<double> ufixed = u;
    assemble_solve(pidx, np, true, true, phi, &u, &ufixed, ok);
  } else {
    bool ok2 = true;
    assemble_solve(pidx, np, true, true, phi, nullptr, nullptr, ok);
    assemble_solve(uidx, nu, false, false, u, nullptr, nullptr, ok2);
    ok = ok && ok2;
  }
  if (!ok) {
    res.X = central_projection(mesh, surface_centroid(mesh));
    res.certificate = certify_sphere_map(F, res.X);
    res.message = "barycentric: the sparse Cholesky solve failed";
    res.time_s = seconds_since(t0);
    return res;
  }
  DBG_T("solve");
  const Eigen::VectorXd va = vertex_areas(mesh);
  Points X(n, 3);
  std::ostringstream msg;
  msg << "barycentric: poles " << N << ", " << S << " (graph distance " << dN[S] << "), date line of "
      << path.size() << " vertices";
  if (annulus) {
    // Dirichlet energies of u and of the lifted phi over the annulus edges.
    double Eu = 0, Ep = 0;
    for (int f = 0; f < nf; ++f)
      for (int a = 0; a < 3; ++a) {
        const int b = (a + 1) % 3;
        const int i = F(f, a), j = F(f, b);
        if (i == N || i == S || j == N || j == S) continue;
        const double du = u[j] - u[i];
        const double dp = phi[j] + 2 * kPi * side[3 * f + b] - phi[i] - 2 * kPi * side[3 * f + a];
        Eu += 0.5 * du * du, Ep += 0.5 * dp * dp;
      }
    double H = Eu > 0 ? std::sqrt(Ep / Eu) : kMaxHeight;
    if (!std::isfinite(H) || !(H > 0)) H = kMaxHeight;
    const double Heff = std::min(H, kMaxHeight);
    // Balance: sum_i A_i tanh(s_i - sigma) = 0 (cos theta = -tanh), decreasing in sigma.
    const double L = -std::log(std::tan(kMinPoleAngle / 2));
    double lo = Heff - L, hi = L;
    if (lo > hi) lo = hi = Heff / 2;
    auto g = [&](double sigma) {
      double acc = 0;
      for (int v = 0; v < n; ++v) {
        if (v == N) acc -= va[v];
        else if (v == S) acc += va[v];
        else acc += va[v] * std::tanh(Heff * u[v] - sigma);
      }
      return acc;
    };
    for (int it = 0; it < 60 && hi - lo > 1e-10; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (g(mid) > 0) lo = mid;
      else hi = mid;
    }
    const double sigma = 0.5 * (lo + hi);
    for (int v = 0; v < n; ++v) {
      if (v == N) X.row(v) << 0, 0, 1;
      else if (v == S) X.row(v) << 0, 0, -1;
      else {
        const double x = Heff * u[v] - sigma;
        const double st = 1.0 / std::cosh(x), ct = -std::tanh(x);
        X.row(v) << st * std::cos(phi[v]), st * std::sin(phi[v]), ct;
      }
    }
    msg << "; cylinder height " << fmt(H) << (H > Heff ? " (capped at " + fmt(Heff) + ")" : "")
        << ", pole angles " << fmt(2 * std::atan(std::exp(-sigma))) << ", "
        << fmt(2 * std::atan(std::exp(-(Heff - sigma))));
  } else {
    for (int v = 0; v < n; ++v) {
      if (v == N) X.row(v) << 0, 0, 1;
      else if (v == S) X.row(v) << 0, 0, -1;
      else {
        const double th = kPi * u[v];
        X.row(v) << std::sin(th) * std::cos(phi[v]), std::sin(th) * std::sin(phi[v]), std::cos(th);
      }
    }
    msg << "; plain Brechbuhler latitude (no pole pair at graph distance >= 3)";
  }
  DBG_T("map");
  const FastCheck chk = fast_check(F, X);
  msg << "; min det " << chk.min_det << ", folds " << chk.folds;
  res.message = msg.str();
  res.iterations = 0;
  finish_rotated(res, F, X, target);
  DBG_T("rotate+certify");
  res.success = res.certificate.valid;
  if (!res.success) describe_failure(res);
  res.time_s = seconds_since(t0);
  return res;
}

// =============================================================================================
InitResult initial_map(const TriMesh& mesh, const Points& target, InitMethod method, const InitOptions& options) {
  switch (method) {
    case InitMethod::Laplace: return laplace_init(mesh, target, options);
    case InitMethod::Tutte: return tutte_init(mesh, target, options);
    case InitMethod::Barycentric: return barycentric_init(mesh, target, options);
    case InitMethod::Auto: break;
  }
  const auto t0 = Clock::now();
  InitResult lap = laplace_init(mesh, target, options);
  InitResult res;
  if (lap.success) {
    res = lap;
    res.attempts.push_back(std::move(lap));
    res.message = "auto: " + res.message;
  } else {
    InitResult tut = tutte_init(mesh, target, options);
    res = tut;
    res.message = "auto: " + lap.message + "; tutte used: " + tut.message;
    res.attempts.push_back(std::move(lap));
    res.attempts.push_back(std::move(tut));
    if (!res.success) res.message += "; both methods failed";
  }
  res.time_s = seconds_since(t0);
  return res;
}

}  // namespace sm
