#pragma once
// Coarse-to-fine start ("--init multilevel"): a valid spherical map that is already close to the
// optimum of eq. 8, built by solving the problem on a decimated mesh and re-inserting the removed
// vertices level by level (a progressive mesh, after Praun & Hoppe 2003's spherical
// parametrization), each insertion keeping the map valid:
//  1. decimate with OpenMesh (sm::collapse_sequence: quadric priority, flip/aspect guards) to
//     about coarse_vertices;
//  2. start the coarse mesh with the auto map (laplace, or tutte) and solve it with the level
//     back-end (eq. 8-10 on the coarse faces, targets = the fine targets of the kept vertices);
//  3. undo the collapses in reverse order. A vertex r split off vertex k is placed inside the
//     kernel of its ring (the spherical polygon where every face around r is positively
//     oriented: since det(p, b, c) = p . (b x c), the kernel is a convex cone), at the analytic
//     centre of that kernel (a few damped Newton steps on sum_f log det_f, from a point next to
//     k that is strictly inside by construction: the faces around r then copy the valid faces
//     around k, and the two re-created faces open up on the side where they are positive);
//     after each insertion the map is valid again, in floating point and by the exact predicate;
//  4. every level_ratio x more vertices the map is re-optimised by the level back-end for at most
//     level_max_iterations steps; the finest level (the input mesh) is not solved here: that is
//     the job of the back-end the caller chose, from this start.
// When the coarse mesh's start is not valid or a vertex cannot be re-inserted (a long coiled tube:
// Tutte's and the Laplacian's maps crowd its far end below double precision, at 1000 vertices as
// at 5000), the whole is tried again from a mesh decimated 4x further, down to a tetrahedron.
// Small meshes (at most 2 x coarse_vertices) get the auto start unchanged when it is valid with
// floating-point dets > 0; otherwise they are refined from a quarter of their size or less.
// SM_MULTILEVEL_DEBUG=1 prints each level's min scaled det and objective (after insertion, after
// the centring sweeps, after the level solve) to stderr.
#include <string>
#include <vector>

#include "init_maps.hpp"
#include "mesh.hpp"
#include "problem.hpp"

namespace sm {

struct MultilevelOptions {
  int coarse_vertices = 1000;      ///< |V| of the coarsest mesh (decimation target)
  double level_ratio = 4.0;        ///< |V| of consecutive levels differs by about this factor (> 1)
  std::string backend = "newton";  ///< back-end that solves the coarse and intermediate levels
  double coarse_tolerance = 1e-4;  ///< tolerance of the coarse solve
  int coarse_max_iterations = 150;
  double level_tolerance = 1e-4;   ///< tolerance of the intermediate solves
  int level_max_iterations = 40;
  double eps_fraction = kDefaultEpsFraction;  ///< of eq. 10, as in the problem to be solved
  /// The coarser levels are solved with eps_fraction x this: a coarse face at its bound is split
  /// into about |F| / |F_level| finer faces, which then start above the finer bound.
  double level_eps_factor = 4.0;
  /// Weight of the target in the placement of a re-inserted vertex (and in the sweeps), relative
  /// to the kernel's barrier: pull = target_pull x |V_level| / (4 pi), i.e. per unit of the
  /// squared mean edge length; 0 places every vertex at the analytic centre of its kernel.
  double target_pull = 1.0;
  int centring_sweeps = 3;         ///< Gauss-Seidel centring passes over the re-inserted vertices and
                                   ///< the vertices they split from, after each level's insertions
  /// Then up to repair_sweeps centring passes without target pull over the vertices of the faces
  /// whose scaled det is below repair_factor x the level's bound (the coarse levels' eps, or
  /// eps_fraction on the input mesh), the set recomputed before each pass, until none is left:
  /// re-inserted vertices land in tiny kernels where the coarser map is compressed, and a
  /// barrier back-end then spends its steps raising its working bound (frog-152850: min scaled
  /// det 4.9e-5 after the sweeps, 1.4e-3 after 20 repair passes). 0: off.
  int repair_sweeps = 20;
  double repair_factor = 2.0;
  InitOptions coarse_init;         ///< options of the auto start of the coarsest mesh
  /// The objective of the coarse and level solves: the paper's eq. 8, or the distortion energy
  /// (SphereProblem::set_distortion_objective, each level's own vertex positions as the rest
  /// shape, objective_lambda x eq. 8). The level's eps is the same fraction of its mean face's
  /// det at every level, so the barrier's central path does not change with the resolution.
  ObjectiveKind objective = ObjectiveKind::Paper;
  double objective_lambda = kDefaultDistortionLambda;
};

/// From this many vertices the distortion objective's multilevel start refines by level_ratio 2
/// and places re-inserted vertices without target pull (multilevel_options).
constexpr int kDistortionFineLevelsVertices = 20000;

/// The multilevel options compute_start and AutoStarts use for a mesh of `vertices` vertices:
/// the defaults with init as the coarse start's options, eps_fraction, and init's level objective.
/// For the distortion objective from kDistortionFineLevelsVertices vertices, level_ratio 2 and
/// target_pull 0 (the pull is towards eq. 7's targets, which the distortion energy does not
/// have): measured on the three shared meshes above 20k, total time 27.4 -> 15.4 s
/// (gargoyle-25953), 39.1 -> 32.4 s (bunny-37706), 108.9 -> 48.0 s (nefertiti-49971, 115 -> 35
/// final steps); below, mixed (camel-9770 16.1 -> 12.0 s, bullet-13878 4.2 -> 9.1 s,
/// frog-9555 3.1 -> 4.3 s) (results/objective/README.md, round 2).
MultilevelOptions multilevel_options(const InitOptions& init, double eps_fraction, int vertices);

/// Coarse-to-fine start for mesh (closed, manifold, genus 0, outward oriented) with targets
/// target (#V x 3 unit vectors, eq. 7). method = Multilevel; success = the certificate holds.
/// iterations = back-end iterations over all levels; message describes the levels. When a step
/// fails (coarse start not valid, a level solve with an invalid end) the auto start of the whole
/// mesh is returned instead, and message says why. Throws std::invalid_argument for bad sizes or
/// options, InputError for a mesh the decimation does not accept.
InitResult multilevel_init(const TriMesh& mesh, const Points& target, const MultilevelOptions& options = {});

/// min over faces of the double-precision det(x_a, x_b, x_c) (no exact sign correction);
/// nonpositive (optional): the number of faces where it is <= 0.
double min_floating_point_det(const Faces& F, const Points& X, int* nonpositive = nullptr);

/// (compute_start.cpp) The auto order as a sequence: the laplace start, the tutte start, the
/// multilevel start, each computed only when the previous one is passed over. A start is offered
/// when it is certified valid and at most 0.1% of its faces have a floating-point det <= 0 (the
/// multilevel start: none; its own fallback to the auto start is not offered again); the others
/// are passed over, their left_because saying why. sm::run_param walks it for --init auto: when
/// its back-end cannot leave the offered start (a failure at step 0, or before any valid iterate
/// better than the start: newton on a tutte start whose smallest det is at rounding level), it
/// calls leave(why) and next() again.
class AutoStarts {
 public:
  AutoStarts(const TriMesh& mesh, const Points& target, const InitOptions& init, double eps_fraction);
  /// Computes the starts that follow in the auto order until one can be offered (current());
  /// false when none is left. Passing over a start that was offered and not left records
  /// "the next start in the auto order was asked for".
  bool next();
  /// The start offered by the last next() that returned true.
  const InitResult& current() const { return attempts_.at(static_cast<size_t>(current_)); }
  bool has_current() const { return current_ >= 0; }
  /// The caller's back-end could not leave current(): why (its left_because, and the message).
  void leave(const std::string& why);
  /// Every start computed so far, in order, each with left_because (empty: offered and not left).
  const std::vector<InitResult>& attempts() const { return attempts_; }
  /// What compute_start returns for InitMethod::Auto: the offered start (after the back-end left
  /// every one, the last offered; when none was offered, the last valid laplace or tutte start,
  /// else the last one computed), the whole chain's message and time, and every start in
  /// attempts (without their maps).
  InitResult result() const;

 private:
  std::string unusable_reason(const InitResult& r, InitMethod expected) const;
  const TriMesh& mesh_;
  const Points& target_;
  InitOptions init_;
  double eps_fraction_;
  int stage_ = 0;     // the next start to compute: 0 laplace, 1 tutte, 2 multilevel, 3 none left
  int current_ = -1;  // index in attempts_ of the offered start
  int last_offered_ = -1;
  std::vector<InitResult> attempts_;
  std::string message_, pending_;  // pending_: why the last start was passed over, for the message
  bool left_ = false, exhausted_ = false;
  double time_s_ = 0;
};

/// (compute_start.cpp) Any start: multilevel_init for InitMethod::Multilevel (eps_fraction and init
/// options taken over), initial_map otherwise; for InitMethod::Auto the first start AutoStarts
/// offers (laplace when it unfolds, else tutte, else the multilevel start; the message and
/// attempts say which were passed over and why). An Auto result's attempts hold no maps.
InitResult compute_start(const TriMesh& mesh, const Points& target, InitMethod method, const InitOptions& init,
                         double eps_fraction);

}  // namespace sm
