// unfold_locally: a valid map pulled towards the target wherever that keeps it valid. Contract in
// init_maps.hpp.
#include "init_maps.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "problem.hpp"  // det3
#include "start_internal.hpp"
#include "timing.hpp"

namespace sm {

using namespace start_internal;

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

}  // namespace sm
