#include "certificate.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "problem.hpp"  // det3

namespace sm {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using CPoint = Kernel::Point_3;

/// Exact sign of det(a, b, c) = a . (b x c) on the stored doubles. CGAL's orientation(p, q, r, s)
/// is the sign of det(q - p, r - p, s - p); with p the origin the differences are exact, so this
/// is the sign of det(a, b, c) (checked by the tests: e_x, e_y, e_z gives +1).
inline int exact_sign(const double* a, const double* b, const double* c) {
  static const CPoint origin(0, 0, 0);
  const CGAL::Orientation o =
      CGAL::orientation(origin, CPoint(a[0], a[1], a[2]), CPoint(b[0], b[1], b[2]), CPoint(c[0], c[1], c[2]));
  return o == CGAL::POSITIVE ? 1 : (o == CGAL::NEGATIVE ? -1 : 0);
}

inline double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// A floating-point det whose sign is the exact sign s, for the rare faces where plain double
/// evaluation gets the sign wrong: the extended-precision value if that agrees, else the smallest
/// double of sign s (0 for an exactly degenerate face).
double agree_with_sign(const double* a, const double* b, const double* c, int s) {
  if (s == 0) return 0.0;
  using L = long double;
  const L d = L(a[0]) * (L(b[1]) * c[2] - L(b[2]) * c[1]) + L(a[1]) * (L(b[2]) * c[0] - L(b[0]) * c[2]) +
              L(a[2]) * (L(b[0]) * c[1] - L(b[1]) * c[0]);
  const double dd = static_cast<double>(d);
  if ((dd > 0 && s > 0) || (dd < 0 && s < 0)) return dd;
  return s * std::numeric_limits<double>::denorm_min();
}

/// Van Oosterom-Strackee on points already normalised.
inline double vo_area(const double* a, const double* b, const double* c) {
  return 2.0 * std::atan2(det3(a, b, c), 1.0 + dot3(a, b) + dot3(b, c) + dot3(c, a));
}

}  // namespace

int orientation_sign(const double* a, const double* b, const double* c) { return exact_sign(a, b, c); }

int orientation_sign(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  if (!a.allFinite() || !b.allFinite() || !c.allFinite()) return 0;
  return exact_sign(a.data(), b.data(), c.data());
}

double spherical_triangle_area(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double na = a.norm(), nb = b.norm(), nc = c.norm();
  if (!(na > 0) || !(nb > 0) || !(nc > 0)) return 0;  // a zero (or NaN) point spans no area
  const Eigen::Vector3d ua = a / na, ub = b / nb, uc = c / nc;
  return vo_area(ua.data(), ub.data(), uc.data());
}

Certificate certify_sphere_map(const Faces& F, const Points& X, const CertificateOptions& options) {
  Certificate cert;
  cert.options = options;
  const Eigen::Index nv = X.rows(), nf = F.rows();
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= nv)
        throw std::invalid_argument("certify_sphere_map: face " + std::to_string(f) + " has vertex index " +
                                    std::to_string(F(f, k)) + " outside [0, " + std::to_string(nv) + ")");

  cert.finite = X.allFinite();
  if (!cert.finite) return cert;  // valid = false; nothing else is checked

  // Points: distance from the unit sphere, and the normalised copies used for the areas.
  std::vector<double> U(static_cast<size_t>(nv) * 3);
  double max_dev = 0;
  for (Eigen::Index i = 0; i < nv; ++i) {
    const double* x = X.data() + 3 * i;  // row-major: x, y, z contiguous
    const double n = std::sqrt(dot3(x, x));
    const double dev = std::abs(n - 1.0);
    if (dev > max_dev) max_dev = dev;  // overflow of |x|^2 gives inf, which is kept
    double* u = U.data() + 3 * i;
    const double inv = n > 0 ? 1.0 / n : 0.0;
    u[0] = x[0] * inv, u[1] = x[1] * inv, u[2] = x[2] * inv;
  }
  cert.max_unit_deviation = max_dev;
  cert.unit_ok = max_dev <= options.unit_tolerance;

  // Faces: exact orientation, floating-point det (for reporting) and signed spherical area.
  int flipped = 0, degenerate = 0, first_bad = -1, min_face = -1;
  double min_det = 0;
  double sum = 0, comp = 0;  // Neumaier-compensated sum of the areas
  const double* Xd = X.data();
  const int* Fd = F.data();  // row-major: the three indices of a face are contiguous
  for (Eigen::Index f = 0; f < nf; ++f) {
    const int ia = Fd[3 * f], ib = Fd[3 * f + 1], ic = Fd[3 * f + 2];
    const double *a = Xd + 3 * ia, *b = Xd + 3 * ib, *c = Xd + 3 * ic;
    const int s = exact_sign(a, b, c);
    if (s <= 0) {
      if (s < 0)
        ++flipped;
      else
        ++degenerate;
      if (first_bad < 0) first_bad = static_cast<int>(f);
    }
    double d = det3(a, b, c);
    if ((d > 0 ? 1 : (d < 0 ? -1 : 0)) != s) d = agree_with_sign(a, b, c, s);  // rare: near-degenerate
    if (min_face < 0 || d < min_det) min_det = d, min_face = static_cast<int>(f);

    const double e = vo_area(U.data() + 3 * ia, U.data() + 3 * ib, U.data() + 3 * ic);
    const double t = sum + e;
    comp += std::abs(sum) >= std::abs(e) ? (sum - t) + e : (e - t) + sum;
    sum = t;
  }
  cert.flipped_faces = flipped;
  cert.degenerate_faces = degenerate;
  cert.first_bad_face = first_bad;
  cert.min_det = min_det;
  cert.min_det_face = min_face;
  cert.orientation_ok = flipped == 0 && degenerate == 0;
  cert.area_sum = sum + comp;
  cert.cover = cert.area_sum / (4.0 * M_PI);
  cert.cover_ok = std::abs(cert.cover - 1.0) <= options.cover_tolerance;
  cert.faces_checked = static_cast<int>(nf);
  cert.valid = cert.finite && cert.orientation_ok && cert.cover_ok && cert.unit_ok;
  return cert;
}

std::string Certificate::report() const {
  auto fmt = [](const char* f, auto... v) {
    char buf[256];
    std::snprintf(buf, sizeof buf, f, v...);
    return std::string(buf);
  };
  std::string r;
  r += valid ? "spherical map: VALID\n" : "spherical map: NOT VALID\n";
  if (!finite) {
    r += "  non-finite coordinates (NaN or inf): nothing else checked\n";
    return r;
  }
  r += fmt("  faces checked:       %d\n", faces_checked);
  r += fmt("  orientation:         %s (flipped %d, degenerate %d, first bad face %d; exact predicate)\n",
           orientation_ok ? "ok" : "FAILED", flipped_faces, degenerate_faces, first_bad_face);
  r += fmt("  min det:             %.6g at face %d\n", min_det, min_det_face);
  r += fmt("  area sum:            %.15g (4 pi = %.15g)\n", area_sum, 4.0 * M_PI);
  r += fmt("  cover:               %.12g: %s (tolerance %.3g)\n", cover, cover_ok ? "ok" : "FAILED",
           options.cover_tolerance);
  r += fmt("  max | |x| - 1 |:     %.3g: %s (tolerance %.3g)\n", max_unit_deviation, unit_ok ? "ok" : "FAILED",
           options.unit_tolerance);
  return r;
}

}  // namespace sm
