// tutte start (paper Section 3.2): Tutte embedding of a disk, inverse stereographic projection,
// Moebius balancing. Contract in init_maps.hpp.
#include "init_maps.hpp"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <vector>

#include "problem.hpp"  // det3
#include "start_internal.hpp"
#include "timing.hpp"

namespace sm {

using namespace start_internal;

namespace {

using cplx = std::complex<double>;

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

}  // namespace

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

}  // namespace sm
