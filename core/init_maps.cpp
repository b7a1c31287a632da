// Initial spherical maps (paper Section 3.2): laplace, tutte, barycentric and auto. See
// init_maps.hpp for the contract; the choices made in each construction are documented above
// its function below.
#include "init_maps.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "problem.hpp"  // det3
#include "timing.hpp"

namespace sm {

const char* to_string(InitMethod m) {
  switch (m) {
    case InitMethod::Auto: return "auto";
    case InitMethod::Laplace: return "laplace";
    case InitMethod::Barycentric: return "barycentric";
    case InitMethod::Tutte: return "tutte";
    case InitMethod::Multilevel: return "multilevel";
    case InitMethod::Given: return "given";
  }
  return "unknown";
}

InitMethod parse_init_method(const std::string& s) {
  if (s == "auto") return InitMethod::Auto;
  if (s == "laplace") return InitMethod::Laplace;
  if (s == "barycentric") return InitMethod::Barycentric;
  if (s == "tutte") return InitMethod::Tutte;
  if (s == "multilevel") return InitMethod::Multilevel;
  throw std::invalid_argument("unknown initial map method '" + s +
                              "' (expected auto, laplace, barycentric, tutte or multilevel)");
}

namespace {

using Clock = std::chrono::steady_clock;
using Vec3 = Eigen::Vector3d;
using cplx = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

std::string fmt(double v, int prec = 3) {
  std::ostringstream s;
  s.precision(prec);
  s << v;
  return s.str();
}

void check_inputs(const TriMesh& mesh, const Points& target, const char* who) {
  const Eigen::Index n = mesh.V.rows();
  if (target.rows() != n)
    throw std::invalid_argument(std::string(who) + ": target has " + std::to_string(target.rows()) +
                                " rows but the mesh has " + std::to_string(n) + " vertices");
  if (mesh.F.rows() == 0) throw std::invalid_argument(std::string(who) + ": the mesh has no faces");
  if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= n)
    throw std::invalid_argument(std::string(who) + ": a face index is outside [0, #V)");
}

inline Vec3 row(const Points& X, int i) { return Vec3(X(i, 0), X(i, 1), X(i, 2)); }

// ---------------------------------------------------------------------------------------------
// Cheap floating-point validity test: folds (det <= 0), min det, and the cover (sum of signed
// spherical areas / 4 pi, Van Oosterom-Strackee, for unit points), computed only when unfolded.
struct FastCheck {
  int folds = 0;
  double min_det = std::numeric_limits<double>::infinity();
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
    const double den = 1.0 + (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) + (b[0] * c[0] + b[1] * c[1] + b[2] * c[2]) +
                       (c[0] * a[0] + c[1] * a[1] + c[2] * a[2]);
    sum += 2.0 * std::atan2(det3(a, b, c), den);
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
    const double d = det3(x + 3 * F(f, 0), x + 3 * F(f, 1), x + 3 * F(f, 2));
    if (!(d > 0)) ++r.folds;
    r.min_det = std::min(r.min_det, d);
  }
  if (r.folds == 0) r.cover = cover_of(F, X);
  return r;
}

// ---------------------------------------------------------------------------------------------
// Connectivity of a closed, manifold, consistently ccw-oriented mesh. Around each vertex v the
// entry k in [ptr[v], ptr[v+1]) holds a face fc[k] of v and the neighbour nbr[k] such that the
// halfedge v -> nbr[k] belongs to fc[k]; in a closed manifold mesh every neighbour occurs once.
struct Conn {
  const Faces& F;
  int n;
  std::vector<int> ptr, fc, nbr;

  Conn(const Faces& F_, int n_) : F(F_), n(n_) {
    VertexFaces vf = vertex_faces(F_, n_);
    ptr = std::move(vf.ptr);
    fc = std::move(vf.idx);
    nbr.resize(fc.size());
    for (int v = 0; v < n; ++v)
      for (int k = ptr[v]; k < ptr[v + 1]; ++k) nbr[k] = next_of(fc[k], v);
  }
  int degree(int v) const { return ptr[v + 1] - ptr[v]; }
  int corner(int f, int v) const { return F(f, 0) == v ? 0 : (F(f, 1) == v ? 1 : 2); }
  int next_of(int f, int v) const { return F(f, (corner(f, v) + 1) % 3); }  // f = (v, x, y): x
  int prev_of(int f, int v) const { return F(f, (corner(f, v) + 2) % 3); }  // f = (v, x, y): y
  int face_with_halfedge(int v, int w) const {  // the face containing v -> w, or -1
    for (int k = ptr[v]; k < ptr[v + 1]; ++k)
      if (nbr[k] == w) return fc[k];
    return -1;
  }
  bool adjacent(int a, int b) const { return face_with_halfedge(a, b) >= 0; }
  // The face after f counter-clockwise (seen from outside) around v: (v, x, y) -> (v, y, z).
  int next_face_ccw(int f, int v) const { return face_with_halfedge(v, prev_of(f, v)); }
  // The link of v, counter-clockwise seen from outside (for each face (v, a, b): a -> b).
  std::vector<int> link_chain(int v) const {
    std::vector<int> chain;
    const int f0 = fc[ptr[v]];
    int f = f0;
    for (int it = 0; it < degree(v); ++it) {
      chain.push_back(next_of(f, v));
      f = next_face_ccw(f, v);
      if (f == f0 || f < 0) break;
    }
    return chain;
  }
  // BFS distances from the sources, not entering excluded vertices; -1 = unreached.
  std::vector<int> bfs(const std::vector<int>& sources, const std::vector<char>* excluded = nullptr) const {
    std::vector<int> d(n, -1), q;
    q.reserve(n);
    for (int s : sources)
      if (d[s] < 0) d[s] = 0, q.push_back(s);
    for (size_t h = 0; h < q.size(); ++h) {
      const int v = q[h];
      for (int k = ptr[v]; k < ptr[v + 1]; ++k) {
        const int w = nbr[k];
        if (d[w] >= 0 || (excluded && (*excluded)[w])) continue;
        d[w] = d[v] + 1;
        q.push_back(w);
      }
    }
    return d;
  }
};

// Uniform-weight Dirichlet graph Laplacian on the unknowns (index[v] >= 0, numbered 0..count-1):
// row i holds the number of neighbours of i not marked in `ignore` on the diagonal and -1 for each
// unknown neighbour. Symmetric positive definite when every component touches a fixed vertex.
Eigen::SparseMatrix<double> dirichlet_laplacian(const Conn& C, const std::vector<int>& index, int count,
                                                const std::vector<char>* ignore) {
  Eigen::SparseMatrix<double> A(count, count);
  if (count == 0) return A;
  Eigen::VectorXi sizes = Eigen::VectorXi::Ones(count);
  for (int v = 0; v < C.n; ++v)
    if (index[v] >= 0)
      for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k) sizes[index[v]] += index[C.nbr[k]] >= 0;
  A.reserve(sizes);
  for (int v = 0; v < C.n; ++v) {
    const int i = index[v];
    if (i < 0) continue;
    int deg = 0;
    for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k) {
      const int w = C.nbr[k];
      if (ignore && (*ignore)[w]) continue;
      ++deg;
      if (index[w] >= 0) A.insert(index[w], i) = -1.0;
    }
    A.insert(i, i) = deg;
  }
  A.makeCompressed();
  return A;
}

// Solves A X = B (A symmetric positive definite) by sparse LDL^T.
bool solve_spd(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& X) {
  if (A.rows() == 0) {
    X.resize(0, B.cols());
    return true;
  }
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  if (ldlt.info() != Eigen::Success) return false;
  X = ldlt.solve(B);
  return ldlt.info() == Eigen::Success && X.allFinite();
}

// Per-vertex area weights: one third of the 3D areas of the faces around each vertex.
Eigen::VectorXd vertex_areas(const TriMesh& mesh) {
  const Eigen::VectorXd fa = face_areas(mesh.V, mesh.F);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(mesh.V.rows());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) a[mesh.F(f, k)] += fa[f] / 3.0;
  const double total = a.sum();
  if (!(total > 0) || !std::isfinite(total)) a.setOnes();  // degenerate geometry: uniform weights
  return a;
}

// Rotates X onto the target, certifies it and stores it in res. If the rotation broke the
// validity of a map that was valid before (possible only for faces with det at rounding level),
// keeps the unrotated map and says so.
void finish_rotated(InitResult& res, const Faces& F, Points X, const Points& target) {
  Points rotated = X;
  rotate_onto(rotated, target);
  Certificate c = certify_sphere_map(F, rotated);
  if (!c.valid) {
    Certificate c0 = certify_sphere_map(F, X);
    if (c0.valid) {
      res.X = std::move(X);
      res.certificate = c0;
      res.message += "; rotating onto the target made it invalid, kept unrotated";
      return;
    }
  }
  res.X = std::move(rotated);
  res.certificate = c;
}

void describe_invalid(InitResult& res) {
  const Certificate& c = res.certificate;
  std::ostringstream s;
  s << "; certificate: INVALID (flipped " << c.flipped_faces << ", degenerate " << c.degenerate_faces << ", cover "
    << c.cover << ", min det " << c.min_det << ")";
  res.message += s.str();
}

InitResult failed_result(const TriMesh& mesh, InitMethod m, const std::string& why, Clock::time_point t0) {
  InitResult res;
  res.method = m;
  res.X = central_projection(mesh, surface_centroid(mesh));
  res.certificate = certify_sphere_map(mesh.F, res.X);
  res.success = false;
  res.message = why;
  res.time_s = seconds_since(t0);
  return res;
}

// ---------------------------------------------------------------------------------------------
// Moebius transformations of the sphere in the stereographic coordinate w of
//   X(w) = (2 Re w, 2 Im w, 1 - |w|^2) / (1 + |w|^2)   (w = 0: north pole, w = inf: south pole),
// which is orientation preserving seen from outside. M = [[a, b], [c, d]]: w -> (a w + b)/(c w + d).
struct Mob {
  cplx a{1, 0}, b{0, 0}, c{0, 0}, d{1, 0};
  Mob operator*(const Mob& o) const {  // composition: (this * o)(w) = this(o(w))
    Mob r;
    r.a = a * o.a + b * o.c;
    r.b = a * o.b + b * o.d;
    r.c = c * o.a + d * o.c;
    r.d = c * o.b + d * o.d;
    return r;
  }
  void normalize() {  // det = 1 (keeps the entries O(1) over many compositions)
    const cplx s = std::sqrt(a * d - b * c);
    const double m = std::abs(s);
    if (m > 0 && std::isfinite(m)) a /= s, b /= s, c /= s, d /= s;
  }
};

// Unit point of w; |w| = inf gives the south pole.
inline void sphere_of(double wr, double wi, double* out) {
  const double r2 = wr * wr + wi * wi;
  if (r2 <= 1.0) {
    const double den = 1.0 + r2;
    out[0] = 2.0 * wr / den, out[1] = 2.0 * wi / den, out[2] = (1.0 - r2) / den;
    return;
  }
  const double rho = std::sqrt(r2);
  if (!std::isfinite(rho)) {
    out[0] = 0, out[1] = 0, out[2] = -1;
    return;
  }
  const double t = 1.0 / rho, den = 1.0 + t * t;  // |w| > 1: use 1/|w|
  out[0] = 2.0 * (wr * t) * t / den, out[1] = 2.0 * (wi * t) * t / den, out[2] = (t * t - 1.0) / den;
}

// The rotation taking the unit vector u to the north pole, as an SU(2) map
// w -> (A w - B) / (conj(B) w + A), A = sqrt((1 + u_z)/2), B = A * (coordinate of u).
Mob rotation_to_north(const Vec3& u) {
  const double uz = std::clamp(u.z(), -1.0, 1.0);
  const double A = std::sqrt(std::max(0.0, (1.0 + uz) / 2.0));
  const double Bm = std::sqrt(std::max(0.0, (1.0 - uz) / 2.0));
  const double h = std::hypot(u.x(), u.y());
  const cplx B = Bm * (h > 0 ? cplx(u.x() / h, u.y() / h) : cplx(1, 0));
  Mob m;
  m.a = A, m.b = -B, m.c = std::conj(B), m.d = A;
  return m;
}

Mob inverse_rotation(const Mob& r) {  // SU(2): [[A, -B], [conj B, A]]^-1 = [[A, B], [-conj B, A]]
  Mob m;
  m.a = std::conj(r.a), m.b = -r.b, m.c = -r.c, m.d = std::conj(r.d);
  return m;
}

// The hyperbolic sphere automorphism with fixed points +-u that moves mass away from u: in the
// frame where u is the north pole it is w -> e^d w. It is x -> ((1-|a|^2)(x-a) - |x-a|^2 a)/|x-a|^2
// (which sends the ball point a = t u to the centre) for e^d = (1+t)/(1-t).
Mob centering_step(const Vec3& u, double d) {
  const Mob R = rotation_to_north(u);
  Mob D;
  D.a = std::exp(0.5 * d), D.d = std::exp(-0.5 * d);
  return inverse_rotation(R) * (D * R);
}

// X_i = sphere(M(z_i)); vertex z_inf is the point w = inf of the plane (before M).
void apply_mobius(const Mob& M, const std::vector<cplx>& z, int z_inf, Points& X) {
  double* x = X.data();
  const int n = static_cast<int>(z.size());
  const double ar = M.a.real(), ai = M.a.imag(), br = M.b.real(), bi = M.b.imag();
  const double cr = M.c.real(), ci = M.c.imag(), dr = M.d.real(), di = M.d.imag();
  for (int i = 0; i < n; ++i) {
    double nr, ni, er, ei;  // numerator and denominator
    if (i == z_inf) nr = ar, ni = ai, er = cr, ei = ci;
    else {
      const double zr = z[i].real(), zi = z[i].imag();
      nr = ar * zr - ai * zi + br, ni = ar * zi + ai * zr + bi;
      er = cr * zr - ci * zi + dr, ei = cr * zi + ci * zr + di;
    }
    const double e2 = er * er + ei * ei;
    if (!(e2 > 0)) {
      x[3 * i] = 0, x[3 * i + 1] = 0, x[3 * i + 2] = -1;
      continue;
    }
    sphere_of((nr * er + ni * ei) / e2, (ni * er - nr * ei) / e2, x + 3 * i);
  }
}

Vec3 weighted_centroid(const Points& X, const Eigen::VectorXd& w, double wsum) {
  double c[3] = {0, 0, 0};
  const double* x = X.data();
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    c[0] += w[i] * x[3 * i], c[1] += w[i] * x[3 * i + 1], c[2] += w[i] * x[3 * i + 2];
  }
  return Vec3(c[0], c[1], c[2]) / wsum;
}

// Positions on a closed chain by 3D arc length, as fractions in [0, 1) starting at chain[s0];
// uniform spacing when some edge has zero or non-finite length.
std::vector<double> arc_fractions(const Points& V, const std::vector<int>& chain, int s0) {
  const int d = static_cast<int>(chain.size());
  std::vector<double> cum(d + 1, 0.0), frac(d);
  bool strictly = true;
  for (int k = 0; k < d; ++k) {
    const double l = (row(V, chain[(s0 + k + 1) % d]) - row(V, chain[(s0 + k) % d])).norm();
    strictly = strictly && l > 0 && std::isfinite(l);
    cum[k + 1] = cum[k] + (std::isfinite(l) ? l : 0.0);
  }
  for (int k = 0; k < d; ++k) frac[k] = strictly ? cum[k] / cum[d] : double(k) / d;
  return frac;
}

}  // namespace

// =============================================================================================
Eigen::Matrix3d best_rotation(const Points& X, const Points& target, const Eigen::VectorXd& weights) {
  if (X.rows() != target.rows() || (weights.size() > 0 && weights.size() != X.rows()))
    throw std::invalid_argument("best_rotation: X has " + std::to_string(X.rows()) + " rows, target " +
                                std::to_string(target.rows()) + ", weights " + std::to_string(weights.size()));
  if (X.rows() == 0 || !X.allFinite() || !target.allFinite()) return Eigen::Matrix3d::Identity();
  // sum_i w_i x_i t_i^T
  const Eigen::Matrix3d H = weights.size() > 0 ? Eigen::Matrix3d(X.transpose() * weights.asDiagonal() * target)
                                               : Eigen::Matrix3d(X.transpose() * target);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((V * U.transpose()).determinant() < 0) D(2, 2) = -1;  // a rotation, never a reflection
  return V * D * U.transpose();                              // R x_i ~ t_i
}

void rotate_onto(Points& X, const Points& target) {
  const Eigen::Matrix3d R = best_rotation(X, target);
  X = (X * R.transpose()).eval();
}

// =============================================================================================
// laplace: starts at the target (eq. 7, normalised); Jacobi iteration
//   v_i <- normalize(sum_{faces k at i} a_k c_k)
// with a_k, c_k area and centroid of the current chord triangle, accumulated in the same pass over
// the faces that counts the folds (det <= 0) of the current iterate; the cover is computed when
// there is no fold. The first valid iterate whose min det reaches laplace_min_det_fraction of the
// mean face's det is kept (the smoothing moves away from the target v^0, so no step more than
// needed); otherwise up to laplace_extra_iterations more steps are made and the valid iterate
// with the largest min det is kept. The result is certified exactly. Stops with
// success = false at the iteration cap (laplace_max_iterations, further limited by a work budget
// of kLaplaceWorkBudget face-steps for very large meshes), when the fold count has not improved
// for laplace_stall_iterations, or when the points collapse (|mean of the points| > 0.9).
// `iterations` = smoothing steps made. No allocation inside the loop.
InitResult laplace_init(const TriMesh& mesh, const Points& target, const InitOptions& options) {
  const auto t0 = Clock::now();
  check_inputs(mesh, target, "laplace_init");
  constexpr double kLaplaceWorkBudget = 3e8;  // face-steps (a few seconds); binds above 6e4 faces at the default cap
  constexpr double kCollapse = 0.9;
  const Faces& F = mesh.F;
  const int n = mesh.num_vertices();
  const int nf = mesh.num_faces();
  InitResult res;
  res.method = InitMethod::Laplace;

  Points X(n, 3), Xn(n, 3), best(n, 3);
  for (int i = 0; i < n; ++i) {
    Vec3 p = row(target, i);
    const double l = p.norm();
    p = (l > 0 && std::isfinite(l)) ? Vec3(p / l) : Vec3(0, 0, 1);
    X.row(i) = p.transpose();
  }
  const int max_it = std::max(0, options.laplace_max_iterations);
  const long long budget_it = static_cast<long long>(kLaplaceWorkBudget / std::max(1, nf));
  const int cap = static_cast<int>(std::min<long long>(max_it, std::max<long long>(100, budget_it)));
  const int stall = std::max(1, options.laplace_stall_iterations);
  const int extra = std::max(0, options.laplace_extra_iterations);
  const double wanted_min_det = options.laplace_min_det_fraction * 8.0 * M_PI / std::max(1, nf);

  int best_folds = std::numeric_limits<int>::max(), best_folds_it = 0;
  int first_valid = -1, best_it = -1;
  double best_min_det = -std::numeric_limits<double>::infinity();
  int it = 0, folds = 0;
  std::string stop;
  for (;; ++it) {
    // One pass over the faces: folds of X and the sums of a_k c_k for the next iterate.
    const double* x = X.data();
    double* acc = Xn.data();
    std::fill(acc, acc + 3 * static_cast<size_t>(n), 0.0);
    folds = 0;
    double min_det = std::numeric_limits<double>::infinity();
    for (int f = 0; f < nf; ++f) {
      const int ia = F(f, 0), ib = F(f, 1), ic = F(f, 2);
      const double *a = x + 3 * ia, *b = x + 3 * ib, *c = x + 3 * ic;
      const double d = det3(a, b, c);
      folds += !(d > 0);
      min_det = std::min(min_det, d);
      const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
      const double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
      const double area2 = std::sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]);  // 2 a_k (constants cancel)
      const double w[3] = {area2 * (a[0] + b[0] + c[0]), area2 * (a[1] + b[1] + c[1]), area2 * (a[2] + b[2] + c[2])};
      for (int k = 0; k < 3; ++k) acc[3 * ia + k] += w[k], acc[3 * ib + k] += w[k], acc[3 * ic + k] += w[k];
    }
    if (!std::isfinite(min_det)) folds = std::max(folds, 1);
    const bool valid = folds == 0 && std::abs(cover_of(F, X) - 1.0) < 1e-6;
    if (valid) {
      if (first_valid < 0) first_valid = it;
      if (min_det > best_min_det) best_min_det = min_det, best_it = it, best = X;
    }
    if (first_valid >= 0) {
      if (best_min_det >= wanted_min_det || it - first_valid >= extra) break;
    } else if (folds < best_folds) {
      best_folds = folds, best_folds_it = it;
    } else if (it - best_folds_it >= stall) {
      stop = "stalled (the fold count did not improve for " + std::to_string(stall) + " iterations)";
      break;
    }
    if (it >= cap) {
      if (first_valid < 0)
        stop = "iteration cap reached (" + std::to_string(cap) +
               (cap < max_it ? ", set by the work budget of " + fmt(kLaplaceWorkBudget, 2) + " face-steps)" : ")");
      break;
    }
    // Next iterate (Jacobi): normalise the sums; collapse test on the mean of the points.
    double mean[3] = {0, 0, 0};
    double* xn = Xn.data();
    for (int i = 0; i < n; ++i) {
      double* p = xn + 3 * i;
      const double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
      if (l > 0 && std::isfinite(l)) p[0] /= l, p[1] /= l, p[2] /= l;
      else p[0] = x[3 * i], p[1] = x[3 * i + 1], p[2] = x[3 * i + 2];  // only degenerate faces: keep
      mean[0] += p[0], mean[1] += p[1], mean[2] += p[2];
    }
    X.swap(Xn);
    const double mnorm = std::sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]) / n;
    if (first_valid < 0 && mnorm > kCollapse) {
      ++it;
      stop = "collapsed (the points gathered into a small cap, |mean| = " + fmt(mnorm) + ")";
      break;
    }
  }
  res.iterations = it;
  if (first_valid < 0) {
    if (stop.empty()) stop = "stopped";
    res.X = X;
    res.certificate = certify_sphere_map(F, res.X);
    res.success = false;
    std::ostringstream s;
    s << "laplace did not unfold: " << stop << "; " << folds << " of " << nf << " faces folded after " << it
      << " iterations (fewest " << best_folds << ", at iteration " << best_folds_it << ")";
    res.message = s.str();
  } else {
    res.X = best;
    res.certificate = certify_sphere_map(F, res.X);
    res.success = res.certificate.valid;
    std::ostringstream s;
    s << "laplace unfolded after " << first_valid << " iterations; kept iterate " << best_it << " of " << it
      << " (min det " << best_min_det << ")";
    res.message = s.str();
    if (!res.success) describe_invalid(res);
  }
  res.time_s = seconds_since(t0);
  return res;
}

// =============================================================================================
// tutte:
//  * removed vertex r: an approximate graph centre, the vertex minimising the larger of its BFS
//    distances to the two ends of a double-sweep graph diameter (ties: larger degree), so that no
//    part of the disk is unusually deep.
//  * boundary: link(r) on the unit circle by 3D arc length, clockwise along the ccw link (which
//    makes the disk's faces ccw in the plane).
//  * interior: uniform (Tutte) weights, one sparse LDL^T solve for both coordinates. Weights
//    > 0 and a convex boundary: a valid planar embedding (Tutte/Floater). Uniform rather than
//    mean-value weights: with MVC the thin planar triangles of meshes with poor triangles folded
//    under the stereographic projection (bunny-502, handle, maxplanck, bullet, nefertiti).
//  * inverse stereographic projection, r at the south pole, after scaling the plane so that the
//    cap beyond the link circle is r's share of the surface area (closed form).
//  * Moebius balancing: the area-weighted centroid (3D vertex areas as weights) is driven to
//    the origin by hyperbolic steps along its direction, each step's length found by a line
//    search (bisection for centroid . direction = 0), shortened until the map stays valid in
//    floating point (no det <= 0, cover 1); up to 20 steps, until |centroid| < 1e-3.
//  * rotate_onto(target), exact certificate. `iterations` = Moebius steps.
InitResult tutte_init(const TriMesh& mesh, const Points& target, const InitOptions& /*options*/) {
  const auto t0 = Clock::now();
  check_inputs(mesh, target, "tutte_init");
  constexpr double kCentreTol = 1e-3;
  const Faces& F = mesh.F;
  const int n = mesh.num_vertices();
  InitResult res;
  res.method = InitMethod::Tutte;
  const Conn C(F, n);

  // --- removed vertex: approximate graph centre.
  int r = 0;
  {
    const std::vector<int> d0 = C.bfs({0});
    const int a = static_cast<int>(std::max_element(d0.begin(), d0.end()) - d0.begin());
    const std::vector<int> da = C.bfs({a});
    const int b = static_cast<int>(std::max_element(da.begin(), da.end()) - da.begin());
    const std::vector<int> db = C.bfs({b});
    int best = std::numeric_limits<int>::max(), best_deg = -1;
    for (int v = 0; v < n; ++v) {
      const int e = std::max(da[v], db[v]);
      if (e < best || (e == best && C.degree(v) > best_deg)) best = e, best_deg = C.degree(v), r = v;
    }
  }
  const std::vector<int> link = C.link_chain(r);

  // --- boundary on the unit circle; interior numbering.
  std::vector<cplx> z(n, cplx(0, 0));
  int ni = 0;
  std::vector<int> idx(n, -1);  // interior index; -1 for r and the boundary
  {
    const std::vector<double> frac = arc_fractions(mesh.V, link, 0);
    std::vector<char> fixed(n, 0);
    for (size_t k = 0; k < link.size(); ++k) z[link[k]] = std::polar(1.0, -2.0 * kPi * frac[k]), fixed[link[k]] = 1;
    fixed[r] = 1;
    for (int v = 0; v < n; ++v)
      if (!fixed[v]) idx[v] = ni++;
  }

  // --- uniform-weight solve: deg(i) z_i - sum_{interior j} z_j = sum_{boundary j} z_j.
  if (ni > 0) {
    const Eigen::SparseMatrix<double> A = dirichlet_laplacian(C, idx, ni, nullptr);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(ni, 2);
    for (int v = 0; v < n; ++v)
      if (idx[v] >= 0)
        for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k)
          if (idx[C.nbr[k]] < 0) rhs(idx[v], 0) += z[C.nbr[k]].real(), rhs(idx[v], 1) += z[C.nbr[k]].imag();
    Eigen::MatrixXd sol;
    if (!solve_spd(A, rhs, sol)) return failed_result(mesh, InitMethod::Tutte, "tutte: the sparse solve failed", t0);
    for (int v = 0; v < n; ++v)
      if (idx[v] >= 0) z[v] = cplx(sol(idx[v], 0), sol(idx[v], 1));
  }

  // --- to the sphere, scaled so that r's cap has r's share of the area.
  const Eigen::VectorXd va = vertex_areas(mesh);
  const double va_sum = va.sum();
  Mob M;
  {
    double star = 0;
    for (int k = C.ptr[r]; k < C.ptr[r + 1]; ++k) {
      const int g = C.fc[k];
      star += 0.5 * (row(mesh.V, F(g, 1)) - row(mesh.V, F(g, 0))).cross(row(mesh.V, F(g, 2)) - row(mesh.V, F(g, 0))).norm();
    }
    double share = star / va_sum;  // the cap below the circle |w| = s has area fraction 1/(1+s^2)
    if (!(share > 0) || !std::isfinite(share)) share = 1.0 / n;
    share = std::clamp(share, 1e-12, 0.5);
    const double s = std::sqrt(1.0 / share - 1.0);
    M.a = std::sqrt(s), M.d = 1.0 / std::sqrt(s);
  }
  const Mob M0 = M;
  Points X(n, 3), Xt(n, 3);
  apply_mobius(M, z, r, X);
  FastCheck chk = fast_check(F, X);
  const FastCheck chk_start = chk;
  Vec3 cen = weighted_centroid(X, va, va_sum);
  const double cen_start = cen.norm();

  // --- Moebius balancing.
  int steps = 0;
  for (int it = 0; it < 20 && cen.norm() > kCentreTol; ++it) {
    const Vec3 u = cen.normalized();
    auto g = [&](double d) {  // centroid . u after a step of length d (only the vertices move)
      Mob Mt = centering_step(u, d) * M;
      Mt.normalize();
      apply_mobius(Mt, z, r, Xt);
      return weighted_centroid(Xt, va, va_sum).dot(u);
    };
    double lo = 0, hi = 2.0 * std::atanh(std::min(cen.norm(), 0.999));  // the step sending c to 0
    while (g(hi) > 0 && hi < 80) lo = hi, hi *= 2;
    for (int k = 0; k < 12; ++k) {
      const double mid = 0.5 * (lo + hi);
      (g(mid) > 0 ? lo : hi) = mid;
    }
    bool accepted = false;
    for (int h = 0; h < 10 && !accepted; ++h) {  // shorten the step until the map stays valid
      Mob Mt = centering_step(u, 0.5 * (lo + hi) / std::pow(2.0, h)) * M;
      Mt.normalize();
      apply_mobius(Mt, z, r, Xt);
      const Vec3 cnew = weighted_centroid(Xt, va, va_sum);
      if (!(cnew.norm() < cen.norm())) continue;
      const FastCheck ct = fast_check(F, Xt);
      if (chk.valid() ? ct.valid() : (ct.finite && ct.folds <= chk.folds))
        M = Mt, X.swap(Xt), chk = ct, cen = cnew, accepted = true;
    }
    if (!accepted) break;
    ++steps;
  }
  res.iterations = steps;
  {
    std::ostringstream s;
    s << "tutte: removed vertex " << r << " (degree " << C.degree(r) << "), " << ni << " interior vertices; " << steps
      << " Moebius steps, |centroid| " << fmt(cen_start, 2) << " -> " << fmt(cen.norm(), 2) << ", min det "
      << chk.min_det;
    if (!chk_start.valid()) s << "; the stereographic image of the computed planar embedding had " << chk_start.folds
                                  << " folded faces (an exact Tutte embedding has none; the computed one is not exact)";
    res.message = s.str();
  }
  finish_rotated(res, F, X, target);
  if (!res.certificate.valid && steps > 0) {  // the float test let an exactly invalid step through
    InitResult plain;
    apply_mobius(M0, z, r, X);
    finish_rotated(plain, F, X, target);
    if (plain.certificate.valid) {
      res.X = std::move(plain.X);
      res.certificate = plain.certificate;
      res.message += "; the balanced map was invalid, kept the unbalanced one" + plain.message;
    }
  }
  res.success = res.certificate.valid;
  if (!res.success) describe_invalid(res);
  res.time_s = seconds_since(t0);
  return res;
}

// =============================================================================================
// barycentric (after Brechbuhler et al.), a variant built to be valid:
//  * poles N, S: the pair at maximal Euclidean distance that is not adjacent (exact O(n^2) for
//    n <= 4000, else double sweeps: farthest from a vertex, farthest from that, ...). If the two
//    are closer than 3 in the graph, S becomes the farthest vertex at graph distance >= 3 from N,
//    so that link(N) and link(S) are disjoint.
//  * removing N and S leaves an annulus bounded by link(N) and link(S). u: uniform-weight
//    harmonic, 0 on link(N), 1 on link(S). phi: uniform-weight harmonic with a 2 pi jump across a
//    BFS shortest vertex path (date line) from link(N) to link(S); on the links phi is spread by
//    3D arc length, increasing ccw around N and clockwise around S (seen from outside). One
//    matrix and one LDL^T factorisation for both: (phi, u) is a Tutte embedding of the annulus in
//    a cylinder.
//  * latitude, two candidates from the same (u, phi), the one valid in floating point with the
//    larger min det is kept:
//    - Mercator: the cylinder (phi, s = H u), H = sqrt(E_phi / E_u) (its conformal height from
//      the two Dirichlet energies; capped at kMaxHeight), to the sphere by the inverse Mercator
//      map cos theta = -tanh(s - sigma), sin theta = 1 / cosh(s - sigma), sigma by a safeguarded
//      Newton iteration so that the area-weighted mean of z is 0. Near-conformal, so the rings
//      around the poles stay well shaped, but the pole caps shrink like e^(-H/2) on long meshes;
//    - linear (Brechbuhler's): theta = th0 + (pi - 2 th0) u, th0 = pi / graph distance of the
//      poles (about one ring). Less clustered on elongated meshes, but its thin fans around the
//      poles can fold as chord triangles (it folds on fox-313 and knight-502 of the shared set).
//    Poles at (0, 0, +-1).
//  * graphs without a pair at distance >= 3 (tiny meshes such as the octahedron): plain
//    Brechbuhler, theta = pi u with u harmonic on the whole mesh, u(N) = 0, u(S) = 1; phi fixed on
//    link(N) only. The tetrahedron (every pair adjacent) gets the tutte map.
//  * rotate_onto(target), exact certificate. `iterations` = 0 (direct solves).
namespace {

std::pair<int, int> diameter_pair(const Points& V, const Conn& C) {
  const int n = static_cast<int>(V.rows());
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
  auto farthest = [&](int from, double& dist) {
    int arg = -1;
    dist = -1;
    for (int j = 0; j < n; ++j) {
      if (j == from) continue;
      const double d = (row(V, from) - row(V, j)).squaredNorm();
      if (d > dist && !C.adjacent(from, j)) dist = d, arg = j;
    }
    return arg;
  };
  int a = 0;
  for (int sweep = 0; sweep < 8; ++sweep) {
    double d;
    const int b = farthest(a, d);
    if (b < 0 || !(d > best)) break;
    best = d, bi = a, bj = b, a = b;
  }
  return {bi, bj};
}

}  // namespace

InitResult barycentric_init(const TriMesh& mesh, const Points& target, const InitOptions& options) {
  const auto t0 = Clock::now();
  check_inputs(mesh, target, "barycentric_init");
  constexpr double kMaxHeight = 24.0;     // cylinder height cap: pole caps >= ~1e-5 rad
  constexpr double kMinPoleAngle = 1e-6;  // bound of the balancing shift
  const Faces& F = mesh.F;
  const int n = mesh.num_vertices();
  const int nf = mesh.num_faces();
  InitResult res;
  res.method = InitMethod::Barycentric;
  const Conn C(F, n);

  auto [N, S] = diameter_pair(mesh.V, C);
  if (N == S || C.adjacent(N, S)) {  // tetrahedron: every pair adjacent
    InitResult t = tutte_init(mesh, target, options);
    t.method = InitMethod::Barycentric;
    t.message = "barycentric: no non-adjacent vertex pair; used the tutte construction: " + t.message;
    t.time_s = seconds_since(t0);
    return t;
  }
  const std::vector<int> dN = C.bfs({N});
  if (dN[S] < 3) {
    int cand = -1;
    double bd = -1;
    for (int v = 0; v < n; ++v)
      if (dN[v] >= 3) {
        const double d = (row(mesh.V, v) - row(mesh.V, N)).squaredNorm();
        if (d > bd) bd = d, cand = v;
      }
    if (cand >= 0) S = cand;
  }
  const bool annulus = dN[S] >= 3;
  const std::vector<int> linkN = C.link_chain(N), linkS = C.link_chain(S);
  std::vector<char> inN(n, 0), inS(n, 0), pole(n, 0);
  for (int v : linkN) inN[v] = 1;
  for (int v : linkS) inS[v] = 1;
  pole[N] = pole[S] = 1;

  // --- date line p_0 .. p_m: p_0 in link(N), p_m in link(S) (annulus: BFS shortest path, which
  // has no chords); otherwise a single vertex of link(N) adjacent to S.
  std::vector<int> path;
  if (annulus) {
    std::vector<int> par(n, -1), q;
    std::vector<char> seen(pole);
    for (int v : linkN) seen[v] = 1, q.push_back(v);
    int hit = -1;
    for (size_t h = 0; h < q.size() && hit < 0; ++h) {
      const int v = q[h];
      for (int k = C.ptr[v]; k < C.ptr[v + 1] && hit < 0; ++k) {
        const int w = C.nbr[k];
        if (seen[w]) continue;
        seen[w] = 1, par[w] = v, q.push_back(w);
        if (inS[w]) hit = w;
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
  if (path.empty())
    return failed_result(mesh, InitMethod::Barycentric, "barycentric: no date line between the poles", t0);
  const int m = static_cast<int>(path.size()) - 1;
  std::vector<char> onpath(n, 0);
  for (int v : path) onpath[v] = 1;

  // --- sides of the date line: right[3 f + k] = 1 for the corner k of a path vertex in a face f
  // on the right of the path (walking from N to S, seen from outside). Around p_k, the faces ccw
  // from the halfedge p_k -> p_{k+1} up to the one with p_{k-1} -> p_k are on the left
  // (p_{-1} = N, p_{m+1} = S).
  std::vector<std::uint8_t> right(3 * static_cast<size_t>(nf), 0);
  for (int k = 0; k <= m; ++k) {
    const int v = path[k];
    const int back = k > 0 ? path[k - 1] : N;
    const int fwd = k < m ? path[k + 1] : S;
    const int g0 = C.face_with_halfedge(v, fwd);
    int g = g0;
    bool left = true;
    for (int it = 0; it < C.degree(v) && g >= 0; ++it) {
      if (!left) right[3 * g + C.corner(g, v)] = 1;
      if (left && C.prev_of(g, v) == back) left = false;
      g = C.next_face_ccw(g, v);
      if (g == g0) break;
    }
  }
  // jump of the lifted phi along the halfedge v -> w: (phi_w + 2 pi jump) - phi_v is continuous.
  auto jump = [&](int v, int w) -> int {
    if (!onpath[v] && !onpath[w]) return 0;
    const int f = C.face_with_halfedge(v, w);
    return int(right[3 * f + C.corner(f, w)]) - int(right[3 * f + C.corner(f, v)]);
  };

  // --- fixed values.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> phi(n, nan), u(n, nan);
  {
    const int sN = static_cast<int>(std::find(linkN.begin(), linkN.end(), path.front()) - linkN.begin());
    const std::vector<double> fN = arc_fractions(mesh.V, linkN, sN);
    for (size_t k = 0; k < linkN.size(); ++k) phi[linkN[(sN + k) % linkN.size()]] = 2 * kPi * fN[k];
    if (annulus) {
      const int sS = static_cast<int>(std::find(linkS.begin(), linkS.end(), path.back()) - linkS.begin());
      const std::vector<double> fS = arc_fractions(mesh.V, linkS, sS);
      for (size_t k = 0; k < linkS.size(); ++k) phi[linkS[(sS + k) % linkS.size()]] = k == 0 ? 0.0 : 2 * kPi * (1 - fS[k]);
      for (int v : linkN) u[v] = 0.0;
      for (int v : linkS) u[v] = 1.0;
    } else {
      u[N] = 0.0, u[S] = 1.0;
    }
  }
  // --- unknowns and solves.
  std::vector<int> pidx(n, -1), uidx(n, -1);
  int np = 0, nu = 0;
  for (int v = 0; v < n; ++v) {
    if (pole[v]) continue;
    if (!inN[v] && !(annulus && inS[v])) pidx[v] = np++;
    if (!annulus) uidx[v] = nu++;
  }
  auto fill_rhs = [&](const std::vector<int>& index, bool with_phi, const std::vector<double>& uval, int ucol,
                      Eigen::MatrixXd& B) {
    for (int v = 0; v < n; ++v) {
      const int i = index[v];
      if (i < 0) continue;
      for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k) {
        const int w = C.nbr[k];
        if (with_phi && !pole[w]) B(i, 0) += (index[w] < 0 ? phi[w] : 0.0) + 2 * kPi * jump(v, w);
        if (ucol >= 0 && index[w] < 0) B(i, ucol) += uval[w];
      }
    }
  };
  if (annulus) {  // no unknown is adjacent to a pole: one matrix, columns phi and u
    const Eigen::SparseMatrix<double> A = dirichlet_laplacian(C, pidx, np, nullptr);
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(np, 2), X2;
    fill_rhs(pidx, true, u, 1, B);
    if (!solve_spd(A, B, X2)) return failed_result(mesh, InitMethod::Barycentric, "barycentric: the sparse solve failed", t0);
    for (int v = 0; v < n; ++v)
      if (pidx[v] >= 0) phi[v] = X2(pidx[v], 0), u[v] = X2(pidx[v], 1);
  } else {
    const Eigen::SparseMatrix<double> Ap = dirichlet_laplacian(C, pidx, np, &pole);
    const Eigen::SparseMatrix<double> Au = dirichlet_laplacian(C, uidx, nu, nullptr);
    Eigen::MatrixXd Bp = Eigen::MatrixXd::Zero(np, 1), Bu = Eigen::MatrixXd::Zero(nu, 1), Xp, Xu;
    fill_rhs(pidx, true, u, -1, Bp);
    fill_rhs(uidx, false, u, 0, Bu);
    if (!solve_spd(Ap, Bp, Xp) || !solve_spd(Au, Bu, Xu))
      return failed_result(mesh, InitMethod::Barycentric, "barycentric: the sparse solve failed", t0);
    for (int v = 0; v < n; ++v) {
      if (pidx[v] >= 0) phi[v] = Xp(pidx[v], 0);
      if (uidx[v] >= 0) u[v] = Xu(uidx[v], 0);
    }
  }

  // --- to the sphere.
  const Eigen::VectorXd va = vertex_areas(mesh);
  Points X(n, 3);
  std::ostringstream msg;
  msg << "barycentric: poles " << N << ", " << S << " (graph distance " << dN[S] << "), date line of " << path.size()
      << " vertices";
  if (annulus) {
    double Eu = 0, Ep = 0;  // Dirichlet energies over the annulus edges (each once)
    for (int v = 0; v < n; ++v) {
      if (pole[v]) continue;
      for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k) {
        const int w = C.nbr[k];
        if (w < v || pole[w]) continue;
        const double du = u[w] - u[v], dp = phi[w] + 2 * kPi * jump(v, w) - phi[v];
        Eu += du * du, Ep += dp * dp;
      }
    }
    double H = std::sqrt(Ep / Eu);
    if (!std::isfinite(H) || !(H > 0)) H = 2 * kPi;
    const double Heff = std::min(H, kMaxHeight);
    // Balance: G(sigma) = sum_i A_i tanh(s_i - sigma) (= -sum A_i z_i) = 0, decreasing in sigma,
    // for sigma in [Heff - L, L] (both pole caps at least kMinPoleAngle).
    const double L = -std::log(std::tan(kMinPoleAngle / 2));
    double lo = std::min(Heff - L, Heff / 2), hi = std::max(L, Heff / 2);
    auto G = [&](double sigma, double* dG) {
      double g = va[S] - va[N], dg = 0;
      for (int v = 0; v < n; ++v) {
        if (pole[v]) continue;
        const double t = std::tanh(Heff * u[v] - sigma);
        g += va[v] * t, dg -= va[v] * (1 - t * t);
      }
      if (dG) *dG = dg;
      return g;
    };
    double sigma = Heff / 2;
    for (int it = 0; it < 50; ++it) {
      double dg;
      const double g = G(sigma, &dg);
      if (std::abs(g) < 1e-12 * va.sum()) break;
      (g > 0 ? lo : hi) = sigma;
      double next = dg < 0 ? sigma - g / dg : 0.5 * (lo + hi);
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      if (std::abs(next - sigma) < 1e-12) break;
      sigma = next;
    }
    for (int v = 0; v < n; ++v) {
      if (v == N) X.row(v) << 0, 0, 1;
      else if (v == S) X.row(v) << 0, 0, -1;
      else {
        const double x = Heff * u[v] - sigma;
        const double st = 1.0 / std::cosh(x), ct = -std::tanh(x);
        X.row(v) << st * std::cos(phi[v]), st * std::sin(phi[v]), ct;
      }
    }
    msg << "; cylinder height " << fmt(H) << (H > Heff ? " (capped at " + fmt(Heff) + ")" : "") << ", pole caps "
        << fmt(2 * std::atan(std::exp(-sigma))) << ", " << fmt(2 * std::atan(std::exp(-(Heff - sigma)))) << " rad";
    // The linear latitude theta = th0 + (pi - 2 th0) u (th0 = pi / graph distance of the poles,
    // about one ring) as the alternative: kept instead when it is valid and has the larger min det
    // (it clusters less on elongated meshes, where the Mercator caps become exponentially small).
    const FastCheck cm = fast_check(F, X);
    Points XL(n, 3);
    const double th0 = kPi / dN[S];
    for (int v = 0; v < n; ++v) {
      if (v == N) XL.row(v) << 0, 0, 1;
      else if (v == S) XL.row(v) << 0, 0, -1;
      else {
        const double th = th0 + (kPi - 2 * th0) * u[v];
        XL.row(v) << std::sin(th) * std::cos(phi[v]), std::sin(th) * std::sin(phi[v]), std::cos(th);
      }
    }
    const FastCheck cl = fast_check(F, XL);
    const bool linear = cl.valid() && (!cm.valid() || cl.min_det > cm.min_det);
    if (linear) X.swap(XL);
    msg << "; latitude " << (linear ? "linear" : "Mercator") << " (min det: Mercator " << cm.min_det
        << (cm.valid() ? "" : " [folded]") << ", linear " << cl.min_det << (cl.valid() ? "" : " [folded]") << ")";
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
  const FastCheck chk = fast_check(F, X);
  msg << "; min det " << chk.min_det << ", folds " << chk.folds;
  res.message = msg.str();
  res.iterations = 0;
  finish_rotated(res, F, X, target);
  res.success = res.certificate.valid;
  if (!res.success) describe_invalid(res);
  res.time_s = seconds_since(t0);
  return res;
}

// =============================================================================================
// unfold_locally: blend weights w_i (start -> target) shrunk only where faces are below the bound.
//  * bound of face f: min_det_fraction * 8 pi/|F|, or half the start's det of f if that is
//    smaller, so that w = 0 (the start) always meets it;
//  * round: every face below the bound (or with a non-finite det) shrinks the weights of its three
//    vertices by `shrink` (set to 0 below 1e-3, so that the loop ends: a face whose three weights
//    are 0 is a start face, above the bound); then the Lipschitz ramp w_j <= min_nbr w_i + ramp
//    (a few Gauss-Seidel sweeps), so that the start and the target are not stitched at one ring,
//    which would fold the faces between them;
//  * the exact certificate of the result (cover 1, no det <= 0); if it fails with every det above
//    the bound (a multiple cover), all weights are halved and the rounds go on.
InitResult unfold_locally(const TriMesh& mesh, const Points& target, const Points& start,
                          const LocalUnfoldOptions& options) {
  const auto t0 = Clock::now();
  check_inputs(mesh, target, "unfold_locally");
  if (start.rows() != target.rows())
    throw std::invalid_argument("unfold_locally: start and target have different numbers of rows");
  const Faces& F = mesh.F;
  const int n = mesh.num_vertices(), nf = mesh.num_faces();
  const Conn C(F, n);
  Points S(n, 3), T(n, 3);
  for (int i = 0; i < n; ++i) {
    Vec3 a = row(start, i), b = row(target, i);
    S.row(i) = (a / a.norm()).transpose();
    const double lb = b.norm();
    T.row(i) = (lb > 0 && std::isfinite(lb) ? Vec3(b / lb) : Vec3(a / a.norm())).transpose();
  }
  const double wanted = options.min_det_fraction * 8.0 * kPi / std::max(1, nf);
  std::vector<double> bound(nf);
  for (int f = 0; f < nf; ++f)
    bound[f] = std::min(wanted, 0.5 * det3(S.data() + 3 * F(f, 0), S.data() + 3 * F(f, 1), S.data() + 3 * F(f, 2)));

  InitResult res;
  res.method = InitMethod::Laplace;
  std::vector<double> w(n, 1.0);
  Points X(n, 3);
  auto blend = [&] {
    for (int i = 0; i < n; ++i) {
      const Vec3 s = row(S, i), t = row(T, i);
      const Vec3 v = (1 - w[i]) * s + w[i] * t;
      const double l = v.norm();
      X.row(i) = (l > 1e-9 ? Vec3(v / l) : s).transpose();  // antipodal blend: keep the start
      if (!(l > 1e-9)) w[i] = 0;
    }
  };
  const double shrink = std::clamp(options.shrink, 0.0, 0.99), ramp = std::max(options.ramp, 1e-6);
  int round = 0, bad = 0;
  bool ok = false;
  for (; round < std::max(1, options.max_rounds); ++round) {
    blend();
    bad = 0;
    std::vector<char> hit(n, 0);
    for (int f = 0; f < nf; ++f) {
      const double d = det3(X.data() + 3 * F(f, 0), X.data() + 3 * F(f, 1), X.data() + 3 * F(f, 2));
      if (!(d > bound[f])) {
        ++bad;
        for (int k = 0; k < 3; ++k) hit[F(f, k)] = 1;
      }
    }
    if (bad == 0) {
      const Certificate c = certify_sphere_map(F, X);
      if (c.valid) {
        ok = true;
        res.certificate = c;
        break;
      }
      for (double& v : w) v *= 0.5;  // every det above the bound but not a 1-cover
      continue;
    }
    for (int i = 0; i < n; ++i)
      if (hit[i]) w[i] = w[i] * shrink < 1e-3 ? 0.0 : w[i] * shrink;
    for (int sweep = 0; sweep < 4; ++sweep)
      for (int i = 0; i < n; ++i)
        for (int k = C.ptr[i]; k < C.ptr[i + 1]; ++k) w[i] = std::min(w[i], w[C.nbr[k]] + ramp);
  }
  int kept = 0, moved = 0;
  for (int i = 0; i < n; ++i) kept += w[i] == 1.0, moved += w[i] == 0.0;
  std::ostringstream msg;
  if (ok) {
    res.X = X;
    res.success = true;
    msg << "unfolded locally in " << round << " rounds: " << kept << " of " << n << " vertices at the target, "
        << moved << " at the start, the rest blended";
  } else {
    res.X = S;
    res.certificate = certify_sphere_map(F, S);
    res.success = res.certificate.valid;
    msg << "local unfolding gave up after " << round << " rounds (" << bad << " faces below the bound); the start "
        << "is returned";
    if (!res.success) describe_invalid(res);
  }
  res.iterations = round;
  res.message = msg.str();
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
    case InitMethod::Multilevel:
      throw std::invalid_argument("initial_map: the multilevel start needs a back-end (sm::multilevel_init, "
                                  "solvers/multilevel)");
    case InitMethod::Given:
      throw std::invalid_argument("initial_map: a given start is not computed");
  }
  const auto t0 = Clock::now();
  InitResult lap = laplace_init(mesh, target, options);
  InitResult res;
  if (lap.success) {
    res = lap;
    res.message = "auto: " + lap.message;
    res.attempts.push_back(std::move(lap));
  } else {
    InitResult tut = tutte_init(mesh, target, options);
    res = tut;
    res.message = "auto: " + lap.message + "; tutte used instead: " + tut.message;
    if (!res.success) res.message += "; both failed";
    res.attempts.push_back(std::move(lap));
    res.attempts.push_back(std::move(tut));
  }
  res.time_s = seconds_since(t0);
  return res;
}

}  // namespace sm
