// Benchmarks of the overlay of two certified spherical maps plus the projection of the merged
// vertices onto both meshes (sm::overlay_spherical_meshes, one call = everything), on procedural
// meshes (no downloaded data needed).
//
// Inputs:
//  - BM_OverlayTubeBumpy: A = bent tube (2 ~ 2.2k faces) with its Tutte map (sm::initial_map), B =
//    bumpy sphere of level 4 (5120 faces) with its central projection, turned by a fixed generic
//    rotation: the "~2k-face x ~5k-face" case of the task (target < 0.1 s).
//  - BM_OverlayBumpy/la/lb: A = bumpy sphere of level la, B = bumpy sphere of level lb (another
//    seed) turned by the same rotation, both with their central projections. Levels 3..6 (1280 ..
//    81920 faces); 6/6 is the "two ~100k-face maps" case (target < 5 s).
//  - BM_CarryAttributes/la/lb: carry_attributes (colours + per-corner coordinates with a seam, on
//    both sides) on the BM_OverlayBumpy pairs, the overlay itself not timed.
//  - BM_OverlaySelf/l: an icosphere's map overlaid with itself: every vertex and edge coincide, so
//    the first attempt fails and one small rotation resolves it (the cost of the degenerate path).
// Maps are certified once per fixture; a benchmark reports an error instead of timing an invalid input.
//
// Counters: V_A, V_B, K (crossings), V (merged vertices = V_A + V_B + K), F (merged faces), retries,
// the per-phase times of the last iteration (locate/trace/triangulate/project, seconds), the size of
// the result (result_MiB) and the process's peak resident memory so far (peak_rss_MiB; benchmarks
// run in increasing size, so it is the high-water mark up to that size). Complexity fit against
// N = V (merged vertices: O(V_A + V_B + K)).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <Eigen/Geometry>
#include <map>
#include <memory>
#include <string>

#include "certificate.hpp"
#include "init_maps.hpp"
#include "overlay.hpp"
#include "shapes.hpp"

namespace {

using namespace sm;

const Eigen::Matrix3d kRot = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();

struct Pair {
  TriMesh a, b;
  Points sa, sb;
  bool valid = false;
  std::string error;
};

void certify(Pair& p) {
  const bool va = certify_sphere_map(p.a.F, p.sa).valid, vb = certify_sphere_map(p.b.F, p.sb).valid;
  p.valid = va && vb;
  if (!p.valid) p.error = std::string("input map not certified valid: ") + (va ? "B" : "A");
}

const Pair& bumpy_pair(int la, int lb) {
  static std::map<std::pair<int, int>, std::unique_ptr<Pair>> cache;
  auto& slot = cache[{la, lb}];
  if (slot) return *slot;
  slot = std::make_unique<Pair>();
  Pair& p = *slot;
  p.a = shapes::bumpy_sphere(la, 0.3, 7u);
  p.b = shapes::bumpy_sphere(lb, 0.3, 8u);
  p.sa = central_projection(p.a, surface_centroid(p.a));
  p.sb = central_projection(p.b, surface_centroid(p.b)) * kRot.transpose();
  certify(p);
  return p;
}

const Pair& tube_pair() {
  static std::unique_ptr<Pair> slot;
  if (slot) return *slot;
  slot = std::make_unique<Pair>();
  Pair& p = *slot;
  p.a = shapes::bent_tube(50, 22, 4.0, 0.5, 2.5);
  const InitResult init = initial_map(p.a, central_projection(p.a, surface_centroid(p.a)), InitMethod::Tutte);
  p.sa = init.X;
  p.b = shapes::bumpy_sphere(4, 0.3, 8u);
  p.sb = central_projection(p.b, surface_centroid(p.b)) * kRot.transpose();
  certify(p);
  return p;
}

const Pair& self_pair(int level) {
  static std::map<int, std::unique_ptr<Pair>> cache;
  auto& slot = cache[level];
  if (slot) return *slot;
  slot = std::make_unique<Pair>();
  Pair& p = *slot;
  p.a = p.b = shapes::icosphere(level);
  p.sa = p.sb = p.a.V;
  certify(p);
  return p;
}

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

void run(benchmark::State& state, const Pair& p) {
  if (!p.valid) return state.SkipWithError(p.error.c_str());
  OverlayResult r;
  for (auto _ : state) {
    r = overlay_spherical_meshes(p.a, p.sa, p.b, p.sb);
    benchmark::DoNotOptimize(r.on_b.V.data());
    benchmark::ClobberMemory();
  }
  const double V = r.on_a.num_vertices(), F = r.on_a.num_faces();
  state.SetComplexityN(static_cast<int64_t>(V));
  state.counters["F_A"] = p.a.num_faces();
  state.counters["F_B"] = p.b.num_faces();
  state.counters["V_A"] = r.num_a_vertices;
  state.counters["V_B"] = r.num_b_vertices;
  state.counters["K"] = r.num_intersections;
  state.counters["V"] = V;
  state.counters["F"] = F;
  state.counters["retries"] = r.retries;
  state.counters["t_locate_s"] = r.time_locate_s;
  state.counters["t_trace_s"] = r.time_trace_s;
  state.counters["t_triangulate_s"] = r.time_triangulate_s;
  state.counters["t_project_s"] = r.time_project_s;
  const double bytes = 3 * V * 3 * sizeof(double) + 2 * F * 3 * sizeof(int) + 2 * F * sizeof(int);
  state.counters["result_MiB"] = bytes / (1024.0 * 1024.0);
  state.counters["peak_rss_MiB"] = peak_rss_mib();
}

void BM_OverlayTubeBumpy(benchmark::State& state) { run(state, tube_pair()); }
void BM_OverlayBumpy(benchmark::State& state) {
  run(state, bumpy_pair(static_cast<int>(state.range(0)), static_cast<int>(state.range(1))));
}
void BM_OverlaySelf(benchmark::State& state) { run(state, self_pair(static_cast<int>(state.range(0)))); }

// Colours and texture coordinates of a mesh, for the carrying benchmark: colours from position,
// coordinates per corner from position with a seam on the plane x = 0 (faces whose centroid has
// x < 0 take u + 0.5), so both kinds of attribute and a seam are carried.
SurfaceAttributes synthetic_attributes(const TriMesh& m) {
  SurfaceAttributes a;
  const Eigen::RowVector3d lo = m.V.colwise().minCoeff(), span = m.V.colwise().maxCoeff() - lo;
  a.colour.resize(m.num_vertices(), 4);
  for (int i = 0; i < m.num_vertices(); ++i) {
    const Eigen::RowVector3d x = (m.V.row(i) - lo).cwiseQuotient(span);
    a.colour.row(i) << x.x(), x.y(), x.z(), 1.0;
  }
  TexCoords corner(3 * m.F.rows(), 2);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const double west = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))).x() < 0 ? 0.5 : 0.0;
    for (int k = 0; k < 3; ++k) {
      const Eigen::RowVector3d x = (m.V.row(m.F(f, k)) - lo).cwiseQuotient(span);
      corner.row(3 * f + k) << x.y() + west, x.z();
    }
  }
  index_corner_uv(corner, a.uv, a.uv_faces);
  return a;
}

// carry_attributes alone (the overlay computed once, outside the timing), on the BM_OverlayBumpy
// pairs: its time beside that benchmark's is what carrying adds to the overlay.
void BM_CarryAttributes(benchmark::State& state) {
  const Pair& p = bumpy_pair(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  if (!p.valid) return state.SkipWithError(p.error.c_str());
  const OverlayResult r = overlay_spherical_meshes(p.a, p.sa, p.b, p.sb);
  const SurfaceAttributes aa = synthetic_attributes(p.a), ab = synthetic_attributes(p.b);
  MergedAttributes m;
  for (auto _ : state) {
    m = carry_attributes(r, p.a.F, aa, p.b.F, ab);
    benchmark::DoNotOptimize(m.a.colour.data());
    benchmark::ClobberMemory();
  }
  state.SetComplexityN(static_cast<int64_t>(r.on_a.num_vertices()));
  state.counters["V"] = r.on_a.num_vertices();
  state.counters["F"] = r.on_a.num_faces();
  state.counters["uv_rows_a"] = static_cast<double>(m.a.uv.rows());
  state.counters["uv_rows_b"] = static_cast<double>(m.b.uv.rows());
}

}  // namespace

BENCHMARK(BM_OverlayTubeBumpy)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OverlayBumpy)
    ->Args({3, 4})
    ->Args({4, 4})
    ->Args({4, 5})
    ->Args({5, 5})
    ->Args({5, 6})
    ->Args({6, 6})
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);
BENCHMARK(BM_OverlaySelf)->Arg(3)->Arg(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CarryAttributes)
    ->Args({3, 4})
    ->Args({4, 5})
    ->Args({5, 5})
    ->Args({6, 6})
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);
