// Benchmarks of the feature stage (paper Section 5) on procedural meshes (no downloaded data):
//  - BM_FeatureStagePair/L: the whole automatic stage for a pair (concavity intensity, regions,
//    region graph of both models, then the matching and the feature-point pairs): A = spiky star
//    on an icosphere of level L (8 spikes), B = the same rotated 50 degrees with another spike
//    length. Levels 3..6 (~1.1k .. 41k vertices each); the 10k-vertex pair (level 5) is the target
//    case (< 0.3 s), the complexity is fitted against N = |V_A| + |V_B|.
//  - BM_Concavity/L, BM_Regions/L: the two per-model steps alone, on A.
//  - BM_ClosedFormRotation/K: the paper's step in closed form on a 41k-vertex map of B: the best
//    rotation of K pairs, the rotated map and its certificate (guide_sphere_map, mode rotation);
//    the figure that stands beside Ipopt's eqs. 12 + 13 solve (target < 10 ms).
// Counters: V (vertices per model), regions_a, regions_b, pairs.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <map>
#include <memory>

#include "guided.hpp"
#include "matching.hpp"
#include "shapes.hpp"

namespace {

using namespace sm;
using namespace sm::features;

struct Pair {
  TriMesh a, b;
};

const Pair& star_pair(int level) {
  static std::map<int, std::unique_ptr<Pair>> cache;
  auto& slot = cache[level];
  if (slot) return *slot;
  slot = std::make_unique<Pair>();
  slot->a = shapes::spiky_star(level, 8, 1.8);
  slot->b = shapes::spiky_star(level, 8, 2.1);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(50 * M_PI / 180, Eigen::Vector3d(0.2, 0.9, -0.4).normalized()).toRotationMatrix();
  slot->b.V = (slot->b.V * R.transpose()).eval();
  return *slot;
}

void BM_FeatureStagePair(benchmark::State& state) {
  const Pair& p = star_pair(static_cast<int>(state.range(0)));
  size_t ra = 0, rb = 0, pairs = 0;
  for (auto _ : state) {
    const ModelFeatures fa = analyse_features(p.a), fb = analyse_features(p.b);
    const FeatureMatch m = match_features(p.a, fa, p.b, fb);
    benchmark::DoNotOptimize(m.points.data());
    ra = fa.regions.regions.size(), rb = fb.regions.regions.size(), pairs = m.points.size();
  }
  state.counters["V"] = p.a.num_vertices();
  state.counters["regions_a"] = static_cast<double>(ra);
  state.counters["regions_b"] = static_cast<double>(rb);
  state.counters["pairs"] = static_cast<double>(pairs);
  state.SetComplexityN(p.a.num_vertices() + p.b.num_vertices());
}
BENCHMARK(BM_FeatureStagePair)->DenseRange(3, 6)->Unit(benchmark::kMillisecond)->Complexity(benchmark::oN);

void BM_Concavity(benchmark::State& state) {
  const Pair& p = star_pair(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(concavity_intensity(p.a).intensity.data());
  state.counters["V"] = p.a.num_vertices();
  state.SetComplexityN(p.a.num_vertices());
}
BENCHMARK(BM_Concavity)->DenseRange(3, 6)->Unit(benchmark::kMillisecond)->Complexity(benchmark::oN);

void BM_Regions(benchmark::State& state) {
  const Pair& p = star_pair(static_cast<int>(state.range(0)));
  const ConcavityResult c = concavity_intensity(p.a);
  for (auto _ : state) benchmark::DoNotOptimize(feature_regions(p.a, c).face_region.data());
  state.counters["V"] = p.a.num_vertices();
  state.SetComplexityN(p.a.num_vertices());
}
BENCHMARK(BM_Regions)->DenseRange(3, 6)->Unit(benchmark::kMillisecond)->Complexity(benchmark::oN);

void BM_ClosedFormRotation(benchmark::State& state) {
  // B's map: the icosphere of level 6 (40962 vertices) is its own valid map; A's = B's rotated.
  static const TriMesh b = shapes::icosphere(6);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  static const Points sa = (b.V * R.transpose()).eval();
  std::vector<Landmark> pairs;
  for (int k = 0; k < state.range(0); ++k) pairs.push_back({k * 97 % b.num_vertices(), k * 97 % b.num_vertices()});
  GuidedOptions o;
  o.mode = GuidedMode::Rotation;
  for (auto _ : state) {
    const GuidedResult g = guide_sphere_map(b, b.V, sa, pairs, o);
    benchmark::DoNotOptimize(g.sphere.data());
  }
  state.counters["V"] = b.num_vertices();
}
BENCHMARK(BM_ClosedFormRotation)->Arg(10)->Arg(60)->Unit(benchmark::kMillisecond);

}  // namespace
