// compute_start: any start by its InitMethod; AutoStarts: the auto order (laplace, tutte, the
// multilevel start) as a sequence that a caller walks on when its back-end cannot leave a start.
// Declared in multilevel.hpp; it needs the multilevel start, hence a back-end (target sm_multilevel).
#include <algorithm>
#include <string>
#include <utility>

#include "multilevel.hpp"
#include "timing.hpp"

namespace sm {

// Fraction of faces with floating-point det <= 0 above which auto does not offer a start (see
// AutoStarts::unusable_reason).
constexpr double kMaxNonpositiveFraction = 1e-3;

MultilevelOptions multilevel_options(const InitOptions& init, double eps_fraction, int vertices) {
  MultilevelOptions o;
  o.eps_fraction = eps_fraction;
  o.coarse_init = init;
  o.objective = init.level_objective, o.objective_lambda = init.level_objective_lambda;
  if (o.objective == ObjectiveKind::Distortion && vertices >= kDistortionFineLevelsVertices)
    o.level_ratio = 2, o.target_pull = 0;
  return o;
}

AutoStarts::AutoStarts(const TriMesh& mesh, const Points& target, const InitOptions& init, double eps_fraction)
    : mesh_(mesh), target_(target), init_(init), eps_fraction_(eps_fraction) {}

// Either no valid start (tutte's construction is exact in theory, but on long thin limbs its
// rounded result folds: twelve spikes of length 6 on a unit icosphere), or one valid by the exact
// predicate with many dets that round to <= 0 in double precision (the tutte starts of dino-3916:
// 634 of 7828 faces, man-17495: 139 of 34986), from which a barrier back-end cannot start. A few
// such faces newton does handle (camel-9770: 1 face, and its tutte start serves better than the
// multilevel one: 824 steps, objective 36.5 against 60 s and 39.5), hence the fraction. The
// multilevel start places every re-inserted vertex inside its ring's kernel, so its dets stay well
// above rounding; it is offered only when it is a multilevel map (not multilevel_init's own
// fallback to the auto start) with every floating-point det > 0.
std::string AutoStarts::unusable_reason(const InitResult& r, InitMethod expected) const {
  if (r.method != expected)  // multilevel_init's own fallback: the auto start of the whole mesh again
    return "the multilevel start could not be built";
  if (!r.success) return expected == InitMethod::Laplace ? "laplace did not unfold" : "no valid start";
  int nonpositive = 0;
  const double mn = min_floating_point_det(mesh_.F, r.X, &nonpositive);
  if (r.method == InitMethod::Multilevel ? !(mn > 0) : nonpositive > kMaxNonpositiveFraction * mesh_.num_faces())
    return "the " + std::string(to_string(r.method)) + " start has " + std::to_string(nonpositive) +
           " faces whose floating-point det is <= 0 (valid only in exact arithmetic)";
  return "";
}

bool AutoStarts::next() {
  const auto t0 = std::chrono::steady_clock::now();
  if (current_ >= 0 && attempts_[current_].left_because.empty())
    leave("the next start in the auto order was asked for");
  current_ = -1;
  while (current_ < 0 && stage_ < 3) {
    InitResult r;
    if (stage_ == 0) {
      r = laplace_init(mesh_, target_, init_);
    } else if (stage_ == 1) {
      r = tutte_init(mesh_, target_, init_);
    } else {
      MultilevelOptions o = multilevel_options(init_, eps_fraction_, mesh_.num_vertices());
      // a small mesh would get its auto start back: refined from a quarter of its size instead,
      // as multilevel_init does when that start is unusable
      if (mesh_.num_vertices() <= 2 * o.coarse_vertices) o.coarse_vertices = std::max(4, mesh_.num_vertices() / 4);
      r = multilevel_init(mesh_, target_, o);
    }
    r.attempts.clear();
    const InitMethod expected = stage_ == 0 ? InitMethod::Laplace : stage_ == 1 ? InitMethod::Tutte : InitMethod::Multilevel;
    const std::string why = unusable_reason(r, expected);
    if (stage_ == 0) {
      message_ = "auto: " + r.message;
    } else if (stage_ == 1) {
      if (!pending_.empty()) message_ += "; " + pending_;
      message_ += "; tutte used instead: " + r.message;
      if (!r.success && !attempts_.front().success) message_ += "; both failed";
    } else {
      message_ += "; " + pending_ +
                  (why.empty() ? ", so the multilevel start was used: " + r.message
                               : ", and the multilevel start did not give a better one (" + r.message + ")");
    }
    ++stage_;
    // the laplace start that did not unfold says so in its message; every other reason is pending
    // until the next start's part of the message
    pending_ = (r.success || r.method != InitMethod::Laplace) ? why : "";
    r.left_because = why;
    attempts_.push_back(std::move(r));
    if (why.empty()) current_ = last_offered_ = static_cast<int>(attempts_.size()) - 1;
  }
  if (current_ < 0 && left_ && !exhausted_) {  // the back-end left the last start of the chain
    message_ += "; " + pending_ + "; no start is left in the auto order";
    exhausted_ = true;
  }
  left_ = false;
  time_s_ += seconds_since(t0);
  return current_ >= 0;
}

void AutoStarts::leave(const std::string& why) {
  if (current_ < 0) return;
  attempts_[current_].left_because = why;
  pending_ = why;
  left_ = true;
}

InitResult AutoStarts::result() const {
  InitResult res;
  if (current_ >= 0) {
    res = attempts_[current_];
  } else if (last_offered_ >= 0) {  // every offered start was left: the last one is what was solved
    res = attempts_[last_offered_];
  } else {
    // None usable: the last valid one, else the last computed (as compute_start did before: the
    // tutte start, valid or not, when the multilevel start did not give a better one).
    int pick = -1;
    for (int i = 0; i < static_cast<int>(attempts_.size()); ++i)
      if (attempts_[i].success && attempts_[i].method != InitMethod::Multilevel) pick = i;
    for (int i = 0; pick < 0 && i < static_cast<int>(attempts_.size()); ++i)
      if (attempts_[i].method != InitMethod::Multilevel) pick = i;
    if (pick < 0 && !attempts_.empty()) pick = static_cast<int>(attempts_.size()) - 1;
    if (pick >= 0) res = attempts_[pick];
  }
  res.attempts = attempts_;
  for (auto& a : res.attempts) a.X.resize(0, 3);  // the maps are not kept twice
  res.message = message_;
  res.time_s = time_s_;
  return res;
}

InitResult compute_start(const TriMesh& mesh, const Points& target, InitMethod method, const InitOptions& init,
                         double eps_fraction) {
  if (method == InitMethod::Multilevel) {
    return multilevel_init(mesh, target, multilevel_options(init, eps_fraction, mesh.num_vertices()));
  }
  if (method != InitMethod::Auto) return initial_map(mesh, target, method, init);
  AutoStarts chain(mesh, target, init, eps_fraction);
  chain.next();
  return chain.result();
}

}  // namespace sm
