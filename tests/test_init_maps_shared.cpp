// Every initial map on the real meshes in ../shared/data/meshes (skipped when the folder is
// absent). tutte must be certified valid on every mesh and auto must succeed; laplace may fail on
// meshes that are not star-shaped (reported, never looped on); barycentric is reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "certificate.hpp"
#include "init_maps.hpp"
#include "topology.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sm;

std::vector<fs::path> shared_meshes() {
  const fs::path dir = fs::path(SM_SOURCE_DIR "/../shared/data/meshes");
  std::vector<fs::path> files;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".obj" || ext == ".off" || ext == ".ply" || ext == ".stl") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(InitMapsShared, EveryMethodOnEverySharedMesh) {
  const std::vector<fs::path> files = shared_meshes();
  if (files.empty()) {
    std::printf("no shared meshes found under %s/../shared/data/meshes\n", SM_SOURCE_DIR);
    GTEST_SKIP() << "shared mesh folder missing";
  }
  std::printf("%-22s %7s %-12s %-7s %6s %9s %11s %7s\n", "mesh", "V", "method", "success", "iters", "time_s",
              "min_det", "flipped");
  std::vector<std::string> failures;
  for (const fs::path& p : files) {
    const LoadedMesh lm = load_and_check_mesh(p.string());
    const TriMesh& mesh = lm.mesh;
    const Points target = central_projection(mesh, surface_centroid(mesh));
    for (InitMethod m : {InitMethod::Laplace, InitMethod::Tutte, InitMethod::Barycentric, InitMethod::Auto}) {
      const InitResult r = initial_map(mesh, target, m);
      const std::string label = m == InitMethod::Auto ? std::string("auto>") + to_string(r.method) : to_string(m);
      std::printf("%-22s %7d %-12s %-7s %6d %9.3f %11.3g %7d\n", p.filename().string().c_str(), mesh.num_vertices(),
                  label.c_str(), r.success ? "yes" : "NO", r.iterations, r.time_s, r.certificate.min_det,
                  r.certificate.flipped_faces);
      if (!r.success) {
        std::printf("    %s\n", r.message.c_str());
        failures.push_back(p.filename().string() + " " + to_string(m));
      }
      EXPECT_EQ(r.success, r.certificate.valid);
      EXPECT_EQ(r.X.rows(), mesh.V.rows());
      if (m != InitMethod::Laplace) {
        EXPECT_TRUE(r.success) << p.filename() << " " << to_string(m) << ": " << r.message;
      }
    }
    std::fflush(stdout);
  }
  std::printf("failures (%zu):", failures.size());
  for (const auto& f : failures) std::printf(" [%s]", f.c_str());
  std::printf("\n");
}

}  // namespace
