// Micro-benchmarks of the per-iteration kernels of the common problem (objective, gradient,
// constraints, Jacobian, Hessian of the Lagrangian), of the exact certificate and of the initial
// maps, on procedural meshes (no downloaded data needed).
//
// Inputs: icospheres of subdivision level 3..6 (642 .. 40962 vertices, 1280 .. 81920 faces).
// The evaluation point X is the icosphere itself (already on the unit sphere) with every vertex
// moved by a small random tangent-ish perturbation and renormalised; the target v^0 is a different
// perturbation of the same kind. The perturbation is a small fraction of the edge length, so X is a
// valid map (checked once with the certificate; a benchmark reports an error otherwise).
// The initial maps run on a star-shaped bumpy sphere of the same levels.
//
// Counters: items_per_second counts faces (items = iterations x |F|); V and F are the mesh sizes;
// the complexity fit (BigO / RMS rows) is against N = |V| (O(N) for the kernels and the
// certificate; best-fitting class for the initial maps).
#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "certificate.hpp"
#include "init_maps.hpp"
#include "problem.hpp"
#include "shapes.hpp"

namespace {

using namespace sm;

constexpr int kMinLevel = 3, kMaxLevel = 6;

/// X = normalize(V + amplitude * edge_length * gaussian), row by row.
Points perturbed(const Points& V, double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0, 1);
  Points X = V;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    X.row(i) += amplitude * Eigen::RowVector3d(N(rng), N(rng), N(rng));
    X.row(i).normalize();
  }
  return X;
}

/// Everything one icosphere level needs, built once per (level, mode) and shared by all
/// benchmarks and all their repetitions.
struct Fixture {
  TriMesh mesh;
  Points X, target;
  std::unique_ptr<SphereProblem> problem;
  std::vector<double> x, lambda;
  bool valid = false;
  std::string error;
};

const Fixture& fixture(int level, ConstraintMode mode) {
  static std::map<std::pair<int, int>, std::unique_ptr<Fixture>> cache;
  auto& slot = cache[{level, static_cast<int>(mode)}];
  if (slot) return *slot;
  slot = std::make_unique<Fixture>();
  Fixture& fx = *slot;
  fx.mesh = shapes::icosphere(level);
  // Mean edge length of an icosphere of level L is about 1.1 / 2^L; perturb by 5% of it.
  const double h = 1.1 / static_cast<double>(1 << level);
  fx.X = perturbed(fx.mesh.V, 0.05 * h, 1000u + static_cast<unsigned>(level));
  fx.target = perturbed(fx.mesh.V, 0.05 * h, 2000u + static_cast<unsigned>(level));
  const Certificate cx = certify_sphere_map(fx.mesh.F, fx.X), ct = certify_sphere_map(fx.mesh.F, fx.target);
  fx.valid = cx.valid && ct.valid;
  if (!fx.valid) fx.error = "perturbed icosphere is not a valid map (level " + std::to_string(level) + ")";
  fx.problem = std::make_unique<SphereProblem>(fx.mesh.F, fx.target, kDefaultEpsFraction, mode);
  fx.x.assign(fx.X.data(), fx.X.data() + fx.X.size());
  std::mt19937 rng(3000u + static_cast<unsigned>(level));
  std::uniform_real_distribution<double> U(-1, 1);
  fx.lambda.resize(static_cast<size_t>(fx.problem->num_constraints()));
  for (auto& l : fx.lambda) l = U(rng);
  return fx;
}

/// Common bookkeeping after a timed loop.
void finish(benchmark::State& state, const Fixture& fx) {
  const int64_t F = fx.mesh.num_faces(), V = fx.mesh.num_vertices();
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * F);
  state.SetComplexityN(V);
  state.counters["V"] = static_cast<double>(V);
  state.counters["F"] = static_cast<double>(F);
}

// ---------------------------------------------------------------------------------------------
// Problem kernels (one evaluation of what Ipopt asks for once per iteration or line-search step).

void BM_Objective(benchmark::State& state) {
  const Fixture& fx = fixture(static_cast<int>(state.range(0)), ConstraintMode::PerFace);
  if (!fx.valid) return state.SkipWithError(fx.error.c_str());
  for (auto _ : state) {
    double f = fx.problem->objective(fx.x.data());
    benchmark::DoNotOptimize(f);
  }
  finish(state, fx);
}

void BM_ObjectiveGradient(benchmark::State& state) {
  const Fixture& fx = fixture(static_cast<int>(state.range(0)), ConstraintMode::PerFace);
  if (!fx.valid) return state.SkipWithError(fx.error.c_str());
  std::vector<double> g(static_cast<size_t>(fx.problem->num_variables()));
  for (auto _ : state) {
    fx.problem->objective_gradient(fx.x.data(), g.data());
    benchmark::DoNotOptimize(g.data());
    benchmark::ClobberMemory();
  }
  finish(state, fx);
}

void BM_Constraints(benchmark::State& state, ConstraintMode mode) {
  const Fixture& fx = fixture(static_cast<int>(state.range(0)), mode);
  if (!fx.valid) return state.SkipWithError(fx.error.c_str());
  std::vector<double> g(static_cast<size_t>(fx.problem->num_constraints()));
  for (auto _ : state) {
    fx.problem->constraints(fx.x.data(), g.data());
    benchmark::DoNotOptimize(g.data());
    benchmark::ClobberMemory();
  }
  finish(state, fx);
  state.counters["rows"] = static_cast<double>(fx.problem->num_constraints());
}

void BM_JacobianValues(benchmark::State& state, ConstraintMode mode) {
  const Fixture& fx = fixture(static_cast<int>(state.range(0)), mode);
  if (!fx.valid) return state.SkipWithError(fx.error.c_str());
  std::vector<double> v(static_cast<size_t>(fx.problem->jacobian_nnz()));
  for (auto _ : state) {
    fx.problem->jacobian_values(fx.x.data(), v.data());
    benchmark::DoNotOptimize(v.data());
    benchmark::ClobberMemory();
  }
  finish(state, fx);
  state.counters["nnz"] = static_cast<double>(fx.problem->jacobian_nnz());
}

void BM_HessianValues(benchmark::State& state, ConstraintMode mode) {
  const Fixture& fx = fixture(static_cast<int>(state.range(0)), mode);
  if (!fx.valid) return state.SkipWithError(fx.error.c_str());
  std::vector<double> v(static_cast<size_t>(fx.problem->hessian_nnz()));
  for (auto _ : state) {
    fx.problem->hessian_values(fx.x.data(), 1.0, fx.lambda.data(), v.data());
    benchmark::DoNotOptimize(v.data());
    benchmark::ClobberMemory();
  }
  finish(state, fx);
  state.counters["nnz"] = static_cast<double>(fx.problem->hessian_nnz());
}

/// Raw dets of every face (what the valid-iterate tracker evaluates at every point).
void BM_FaceDets(benchmark::State& state) {
  const Fixture& fx = fixture(static_cast<int>(state.range(0)), ConstraintMode::PerFace);
  if (!fx.valid) return state.SkipWithError(fx.error.c_str());
  std::vector<double> d(static_cast<size_t>(fx.problem->num_faces()));
  for (auto _ : state) {
    fx.problem->face_dets(fx.x.data(), d.data());
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  finish(state, fx);
}

// ---------------------------------------------------------------------------------------------
// Exact certificate of a valid map.

void BM_CertifySphereMap(benchmark::State& state) {
  const Fixture& fx = fixture(static_cast<int>(state.range(0)), ConstraintMode::PerFace);
  if (!fx.valid) return state.SkipWithError(fx.error.c_str());
  bool valid = true;
  for (auto _ : state) {
    Certificate c = certify_sphere_map(fx.mesh.F, fx.X);
    valid = valid && c.valid;
    benchmark::DoNotOptimize(c);
  }
  if (!valid) return state.SkipWithError("certificate rejected the benchmark map");
  finish(state, fx);
}

// ---------------------------------------------------------------------------------------------
// Initial maps on a star-shaped bumpy sphere (amplitude 0.3).

struct InitFixture {
  TriMesh mesh;
  Points target;
};

const InitFixture& init_fixture(int level) {
  static std::map<int, std::unique_ptr<InitFixture>> cache;
  auto& slot = cache[level];
  if (slot) return *slot;
  slot = std::make_unique<InitFixture>();
  slot->mesh = shapes::bumpy_sphere(level, 0.3, 7u);
  slot->target = central_projection(slot->mesh, surface_centroid(slot->mesh));
  return *slot;
}

void BM_InitialMap(benchmark::State& state, InitMethod method) {
  const InitFixture& fx = init_fixture(static_cast<int>(state.range(0)));
  int iterations = 0;
  bool success = true;
  for (auto _ : state) {
    InitResult r = initial_map(fx.mesh, fx.target, method);
    iterations = r.iterations;
    success = success && r.success;
    benchmark::DoNotOptimize(r.X.data());
  }
  if (!success) return state.SkipWithError("initial map was not certified valid");
  const int64_t F = fx.mesh.num_faces(), V = fx.mesh.num_vertices();
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * F);
  state.SetComplexityN(V);
  state.counters["V"] = static_cast<double>(V);
  state.counters["F"] = static_cast<double>(F);
  state.counters["init_iterations"] = iterations;
}

// ---------------------------------------------------------------------------------------------

void Levels(benchmark::internal::Benchmark* b) {
  for (int l = kMinLevel; l <= kMaxLevel; ++l) b->Arg(l);
  b->ArgName("level");
  b->Complexity(benchmark::oN);
}

void SlowLevels(benchmark::internal::Benchmark* b) {
  Levels(b);
  b->Unit(benchmark::kMillisecond);
}

/// The initial maps solve sparse linear systems (Tutte, barycentric), which are not O(N): let the
/// library pick the best-fitting complexity class; at least 2 s per level so level 6 runs > 1 time.
void InitLevels(benchmark::internal::Benchmark* b) {
  SlowLevels(b);
  b->Complexity(benchmark::oAuto);
  b->MinTime(2.0);
}

BENCHMARK(BM_Objective)->Apply(Levels);
BENCHMARK(BM_ObjectiveGradient)->Apply(Levels);
BENCHMARK(BM_FaceDets)->Apply(Levels);
BENCHMARK_CAPTURE(BM_Constraints, per_face, ConstraintMode::PerFace)->Apply(Levels);
BENCHMARK_CAPTURE(BM_Constraints, paper, ConstraintMode::Paper)->Apply(Levels);
BENCHMARK_CAPTURE(BM_JacobianValues, per_face, ConstraintMode::PerFace)->Apply(Levels);
BENCHMARK_CAPTURE(BM_JacobianValues, paper, ConstraintMode::Paper)->Apply(Levels);
BENCHMARK_CAPTURE(BM_HessianValues, per_face, ConstraintMode::PerFace)->Apply(Levels);
BENCHMARK_CAPTURE(BM_HessianValues, paper, ConstraintMode::Paper)->Apply(Levels);
BENCHMARK(BM_CertifySphereMap)->Apply(SlowLevels);
BENCHMARK_CAPTURE(BM_InitialMap, laplace, InitMethod::Laplace)->Apply(InitLevels);
BENCHMARK_CAPTURE(BM_InitialMap, tutte, InitMethod::Tutte)->Apply(InitLevels);
BENCHMARK_CAPTURE(BM_InitialMap, barycentric, InitMethod::Barycentric)->Apply(InitLevels);

}  // namespace
