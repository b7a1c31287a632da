// The viewer page in a browser (label browser; scripts/test.sh runs it): a morph of two generated
// shapes writes DIR/viewer.html, viewer/test/check_viewer.mjs drives it in headless Debian Chromium
// through playwright-core (loads from file:// with no console error and no request, slider, play,
// pause, wireframe, orbit and reset; see that file), and here its screenshots at t = 0 and t = 1
// are compared with the frames the same morph rendered through OSMesa (render/), which use the
// same camera: the silhouettes (pixels unlike the background) must overlap with an IoU of at least
// 0.95, while the silhouettes of A and B themselves overlap far less (so a viewer that showed A at
// t = 1, or a wrong camera, fails). The same for the standalone page (build/viewer/viewer.html)
// with the morph's .glb files opened through its file picker.
//
// Without Chromium, Node.js, viewer/node_modules or the viewer template in this build, the tests
// are skipped with a message saying what is missing, except under CI=true, where that fails.
// SM_VIEWER_TEST_KEEP=DIR keeps what each test made (the morph, the screenshots) in DIR/<test>.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "mesh_io.hpp"
#include "png_image.hpp"
#include "program_test.hpp"
#include "shapes.hpp"
#include "viewer_page.hpp"

namespace {

namespace fs = std::filesystem;
using sm::testing::Image;
using sm::testing::read_png;

std::string chromium_path() {
  const char* env = std::getenv("SM_CHROMIUM");
  return env && *env ? env : "/usr/bin/chromium";
}

bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

// What this machine lacks for the browser test, or "".
std::string missing_prerequisite() {
  if (sm::viewer_template().empty()) return "this build has no viewer template: " + std::string(sm::viewer_template_missing());
  if (!fs::exists(chromium_path())) return "no Chromium at " + chromium_path() + " (scripts/setup.sh installs Debian's chromium)";
  if (std::string(SM_NODE).empty()) return "Node.js (node) was not found when this build was configured";
  if (!fs::exists(fs::path(SM_SOURCE_DIR) / "viewer/node_modules/playwright-core/package.json"))
    return "viewer/node_modules/playwright-core is missing (run `npm ci` in viewer/, as scripts/setup.sh does)";
  return "";
}

// Skips loudly, or fails under CI=true, when the browser test cannot run here.
#define SM_REQUIRE_BROWSER()                                                                         \
  do {                                                                                               \
    const std::string why_ = missing_prerequisite();                                                 \
    if (!why_.empty()) {                                                                             \
      if (in_ci()) FAIL() << "CI=true, and the browser test cannot run: " << why_;                   \
      GTEST_SKIP() << "BROWSER TEST SKIPPED (it does not pass here, it did not run): " << why_;      \
    }                                                                                                \
  } while (0)

// Pixels that differ from the image's background (the colour of its top-left corner, which the
// framing's margin keeps empty) by more than 40 in some channel.
struct Mask {
  int n = 0;                 // n x n
  std::vector<char> on;
  int count() const { return static_cast<int>(std::count(on.begin(), on.end(), 1)); }
};

// The silhouette of im's central square (the narrower side: both renderers give it the field of
// view phi, so that square is the whole of a square frame), sampled at n x n.
Mask silhouette(const Image& im, int n) {
  Mask m;
  m.n = n;
  m.on.assign(static_cast<size_t>(n) * n, 0);
  if (im.width == 0) return m;
  const int s = std::min(im.width, im.height), x0 = (im.width - s) / 2, y0 = (im.height - s) / 2;
  const std::array<int, 3> bg = im.at(0, 0);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int sx = x0 + static_cast<int>((x + 0.5) * s / n), sy = y0 + static_cast<int>((y + 0.5) * s / n);
      const std::array<int, 3> c = im.at(sx, sy);
      int d = 0;
      for (int j = 0; j < 3; ++j) d = std::max(d, std::abs(c[j] - bg[j]));
      m.on[static_cast<size_t>(y) * n + x] = d > 40;
    }
  return m;
}

double iou(const Mask& a, const Mask& b) {
  int both = 0, either = 0;
  for (size_t i = 0; i < a.on.size(); ++i) {
    both += a.on[i] && b.on[i];
    either += a.on[i] || b.on[i];
  }
  return either ? static_cast<double>(both) / either : 1.0;
}

constexpr int kFrame = 256;       // the morph's --size (square)
constexpr double kMatch = 0.95;   // IoU of the viewer's silhouette with the frame of the same shape

// The morph of each test: A = a bumpy ellipsoid, B = a sphere with six long spikes (silhouettes far
// apart), frames at t = 0 and t = 1.
class Viewer : public sm::testing::ProgramTest {
 protected:
  Viewer() : ProgramTest(SM_CLI, "sm_test_viewer_") {}

  void SetUp() override {
    ProgramTest::SetUp();
    SM_REQUIRE_BROWSER();
    sm::TriMesh a = sm::shapes::bumpy_sphere(2, 0.3, 3);
    a.V.col(0) *= 1.8;
    a.V.col(1) *= 0.55;
    sm::write_mesh(p("a.off"), a);
    sm::write_mesh(p("b.obj"), sm::shapes::spiky_star(2, 6, 1.8));
    ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("out") + " --frames 2 --size " +
                  std::to_string(kFrame) + "x" + std::to_string(kFrame) + " --no-gif -q"), 0) << out_;
    std::ifstream in(p("out/stats.json"));
    stats_ = nlohmann::json::parse(in);
  }

  // SM_VIEWER_TEST_KEEP=DIR keeps each test's folder (morph, screenshots, result.json) as DIR/<test name>.
  void TearDown() override {
    const char* keep = std::getenv("SM_VIEWER_TEST_KEEP");
    if (keep && *keep) {
      std::error_code ec;
      const fs::path to = fs::path(keep) / ::testing::UnitTest::GetInstance()->current_test_info()->name();
      fs::remove_all(to, ec);
      fs::create_directories(to.parent_path(), ec);
      fs::copy(dir_, to, fs::copy_options::recursive, ec);
    }
    ProgramTest::TearDown();
  }

  // Runs check_viewer.mjs on page (with files opened through its picker when given) into DIR/shots.
  nlohmann::json check_page(const std::string& page, const std::string& files = "") {
    const std::string cmd = std::string(SM_NODE) + " " + SM_SOURCE_DIR + "/viewer/test/check_viewer.mjs --page " + page +
                            " --out " + p("shots") + " --chromium " + chromium_path() +
                            (files.empty() ? "" : " --files " + files) + " > " + p("browser.log") + " 2>&1";
    const int rc = std::system(cmd.c_str());
    std::ifstream log(p("browser.log"));
    const std::string text((std::istreambuf_iterator<char>(log)), {});
    std::cout << text;
    EXPECT_EQ(rc, 0) << "check_viewer.mjs failed:\n" << text;
    std::ifstream in(p("shots/result.json"));
    if (!in) {
      ADD_FAILURE() << "no result.json";
      return {};
    }
    return nlohmann::json::parse(in);
  }

  // The screenshots at t = 0 and t = 1 show A and B as the frames do, and A and B differ enough
  // for that to mean something.
  void expect_screenshots_match_frames() {
    const Mask frame_a = silhouette(read_png(p("out/frames/frame_0000.png")), kFrame);
    const Mask frame_b = silhouette(read_png(p("out/frames/frame_0001.png")), kFrame);
    const Mask view_0 = silhouette(read_png(p("shots/t0.png")), kFrame);
    const Mask view_1 = silhouette(read_png(p("shots/t1.png")), kFrame);
    const double a_b = iou(frame_a, frame_b), match_0 = iou(view_0, frame_a), match_1 = iou(view_1, frame_b);
    const double cross_0 = iou(view_0, frame_b), cross_1 = iou(view_1, frame_a);
    std::cout << "silhouette IoU: viewer t=0 vs frame A " << match_0 << ", viewer t=1 vs frame B " << match_1
              << "; frame A vs frame B " << a_b << ", viewer t=0 vs B " << cross_0 << ", viewer t=1 vs A " << cross_1
              << " (pixels: A " << frame_a.count() << ", B " << frame_b.count() << ", view 0 " << view_0.count()
              << ", view 1 " << view_1.count() << " of " << kFrame * kFrame << ")\n";
    ASSERT_GT(frame_a.count(), kFrame * kFrame / 20) << "frame A shows almost nothing";
    ASSERT_LT(a_b, 0.8) << "A and B look too much alike for the comparison to tell them apart";
    EXPECT_GE(match_0, kMatch) << "the viewer at t = 0 does not show what frame_0000.png (A) shows";
    EXPECT_GE(match_1, kMatch) << "the viewer at t = 1 does not show what frame_0001.png (B) shows";
    EXPECT_LT(cross_0, match_0 - 0.1);
    EXPECT_LT(cross_1, match_1 - 0.1);
  }

  void expect_counts(const nlohmann::json& r) {
    ASSERT_TRUE(r.contains("initial")) << r.dump(2);
    EXPECT_EQ(r["initial"]["morph"]["vertices"], stats_["merged"]["vertices"]);
    EXPECT_EQ(r["initial"]["morph"]["faces"], stats_["merged"]["faces"]);
    EXPECT_EQ(r["initial"]["spheres"][0]["vertices"], stats_["a"]["vertices"]);
    EXPECT_EQ(r["initial"]["spheres"][1]["vertices"], stats_["b"]["vertices"]);
    EXPECT_EQ(r["initial"]["spheres"][1]["faces"], stats_["b"]["faces"]);
    EXPECT_TRUE(r["console_errors"].empty()) << r["console_errors"].dump();
    EXPECT_TRUE(r["requests"].empty()) << r["requests"].dump();
    std::cout << "page " << r["bytes"] << " bytes; chromium launch " << r["launch_ms"] << " ms, ready after "
              << r["ready_ms"] << " ms; in the page (ms since navigation): " << r["timings"].dump()
              << "; playing: " << r["play_fps"] << " frames/s\n";
  }

  nlohmann::json stats_;
};

TEST_F(Viewer, MorphPageShowsTheMorphAsTheFramesDo) {
  ASSERT_TRUE(stats_["viewer"]["written"].get<bool>()) << stats_["viewer"].dump();
  const nlohmann::json r = check_page(p("out/viewer.html"));
  expect_counts(r);
  EXPECT_EQ(r["initial"]["source"], "embedded");
  EXPECT_EQ(r["bytes"], stats_["viewer"]["bytes"]);
  expect_screenshots_match_frames();
}

TEST_F(Viewer, StandalonePageOpensTheMorphFiles) {
  const std::string page = SM_VIEWER_STANDALONE;
  ASSERT_TRUE(fs::exists(page)) << page << ": the standalone viewer is built with the template";
  const nlohmann::json r =
      check_page(page, p("out/morph.glb") + " " + p("out/sphere_a.glb") + " " + p("out/sphere_b.glb"));
  expect_counts(r);
  EXPECT_EQ(r["initial"]["source"], "files");
  expect_screenshots_match_frames();
}

}  // namespace
