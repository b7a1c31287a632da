// compute_start: any start by its InitMethod, and the last step of the auto chain (the multilevel
// start when neither laplace nor tutte gives a map a barrier back-end can start from). Declared in
// multilevel.hpp; it needs the multilevel start, hence a back-end (target sm_multilevel).
#include <string>

#include "multilevel.hpp"

namespace sm {

// Fraction of faces with floating-point det <= 0 above which compute_start does not use an auto
// start (see there).
constexpr double kMaxNonpositiveFraction = 1e-3;

InitResult compute_start(const TriMesh& mesh, const Points& target, InitMethod method, const InitOptions& init,
                         double eps_fraction) {
  MultilevelOptions o;
  o.eps_fraction = eps_fraction;
  o.coarse_init = init;
  if (method == InitMethod::Multilevel) return multilevel_init(mesh, target, o);
  InitResult r = initial_map(mesh, target, method, init);
  int nonpositive = 0;
  if (r.success) min_floating_point_det(mesh.F, r.X, &nonpositive);
  if (method != InitMethod::Auto || (r.success && nonpositive <= kMaxNonpositiveFraction * mesh.num_faces())) return r;
  // Either no valid start (tutte's construction is exact in theory, but on long thin limbs its
  // rounded result folds: twelve spikes of length 6 on a unit icosphere), or one valid by the exact predicate
  // with many dets that round to <= 0 in double precision (the tutte starts of dino-3916: 634 of
  // 7828 faces, man-17495: 139 of 34986), from which a barrier back-end cannot start. A few such
  // faces newton does handle (camel-9770: 1 face, and its tutte start serves better than the
  // multilevel one: 824 steps, objective 36.5 against 60 s and 39.5), hence the fraction. The
  // multilevel start places every re-inserted vertex inside its ring's kernel, so its dets stay
  // well above rounding.
  const std::string why = r.success ? "the " + std::string(to_string(r.method)) + " start has " +
                                          std::to_string(nonpositive) +
                                          " faces whose floating-point det is <= 0 (valid only in exact arithmetic)"
                                    : "no valid start";
  InitResult ml = multilevel_init(mesh, target, o);
  if (ml.success && ml.method == InitMethod::Multilevel && min_floating_point_det(mesh.F, ml.X) > 0) {
    ml.message = r.message + "; " + why + ", so the multilevel start was used: " + ml.message;
    ml.attempts.insert(ml.attempts.begin(), r);
    ml.time_s += r.time_s;
    return ml;
  }
  r.message += "; " + why + ", and the multilevel start did not give a better one (" + ml.message + ")";
  return r;
}

}  // namespace sm
