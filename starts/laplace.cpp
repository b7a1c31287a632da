// laplace start (paper Section 3.2): projected Laplacian smoothing until unfolded. Contract in
// init_maps.hpp.
#include "init_maps.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "problem.hpp"  // det3
#include "start_internal.hpp"
#include "timing.hpp"

namespace sm {

using namespace start_internal;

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

}  // namespace sm
