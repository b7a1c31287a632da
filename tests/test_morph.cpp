// `spheremorph morph` as a user meets it: the outputs and their names, the merged meshes on both
// shapes, the vertex correspondence files, the stats record, the refusals (bad mesh, uncertified
// map, unusable DIR) that leave no morph outputs behind, the removal of staging directories
// that killed morphs left, and viewer.html (written when the build has the viewer template).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "mesh_io.hpp"
#include "render.hpp"
#include "shapes.hpp"
#include "program_test.hpp"
#include "topology.hpp"
#include "viewer_page.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sm;

class Morph : public sm::testing::ProgramTest {
 protected:
  Morph() : ProgramTest(SM_CLI, "sm_test_morph_") {}
  void SetUp() override {
    ProgramTest::SetUp();
    write_mesh(p("a.off"), shapes::bumpy_sphere(2, 0.3, 3));
    write_mesh(p("b.obj"), shapes::spiky_star(2, 6, 1.8));
    std::ofstream(p("open.off")) << "OFF\n4 3 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n";
  }
  // No morph output (and no staging directory) in dir.
  static void expect_no_outputs(const fs::path& dir) {
    for (const char* n :
         {"merged_a.obj", "merged_b.obj", "merged_a.mtl", "merged_b.mtl", "texture_a.png", "texture_b.png", "a_on_b.csv",
          "b_on_a.csv", "morph.glb", "sphere_a.glb", "sphere_b.glb", "viewer.html", "frames", "morph.gif", "stats.json"})
      EXPECT_FALSE(fs::exists(dir / n)) << (dir / n);
    if (!fs::is_directory(dir)) return;
    for (const auto& e : fs::directory_iterator(dir)) {
      EXPECT_EQ(e.path().filename().string().rfind(".morph-staging", 0), std::string::npos) << e.path();
    }
  }
};

// One correspondence file: the header, a row per vertex of src (in its order) naming a face of dst
// and coordinates in [0, 1] summing to 1 that, applied to that face's corners on dst, give the
// position merged (merged_b.obj for A on B, merged_a.obj for B on A) has for the vertex (merged row
// offset + i).
void check_correspondence_file(const std::string& path, const TriMesh& src, const TriMesh& dst, const TriMesh& merged,
                               int offset) {
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  std::string line;
  ASSERT_TRUE(std::getline(in, line)) << path;
  EXPECT_EQ(line, "vertex,face,u,v,w") << path;
  const double tol = 1e-12 * (dst.V.colwise().maxCoeff() - dst.V.colwise().minCoeff()).norm();
  int rows = 0;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::vector<std::string> field;
    for (std::string x; std::getline(row, x, ',');) field.push_back(x);
    ASSERT_EQ(field.size(), 5u) << path << ": " << line;
    const int vertex = std::stoi(field[0]), face = std::stoi(field[1]);
    ASSERT_EQ(vertex, rows) << path << ": vertices in the source mesh's order";
    ASSERT_TRUE(face >= 0 && face < dst.num_faces()) << path << ": " << line;
    const double w[3] = {std::stod(field[2]), std::stod(field[3]), std::stod(field[4])};
    Eigen::RowVector3d pos = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(w[k], -1e-12) << path << ": " << line;
      EXPECT_LE(w[k], 1 + 1e-12) << path << ": " << line;
      pos += w[k] * dst.V.row(dst.F(face, k));
    }
    EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-12) << path << ": " << line;
    EXPECT_LE((pos - merged.V.row(offset + vertex)).norm(), tol) << path << ": " << line;
    ++rows;
  }
  EXPECT_EQ(rows, src.num_vertices()) << path;
}

TEST_F(Morph, WritesEveryOutputWithConsistentMergedMeshes) {
  const std::string out = p("out");
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + out +
                " --solver newton --frames 4 --size 48x40 -q"), 0) << out_;
  for (const char* n : {"merged_a.obj", "merged_b.obj", "a_on_b.csv", "b_on_a.csv", "morph.glb", "sphere_a.glb",
                        "sphere_b.glb", "morph.gif", "stats.json"})
    EXPECT_TRUE(fs::exists(fs::path(out) / n)) << n;
  for (int k = 0; k < 4; ++k) {
    char name[32];
    std::snprintf(name, sizeof(name), "frames/frame_%04d.png", k);
    EXPECT_TRUE(fs::exists(fs::path(out) / name)) << name;
  }
  EXPECT_FALSE(fs::exists(fs::path(out) / "frames/frame_0004.png"));

  const TriMesh ma = read_mesh(out + "/merged_a.obj"), mb = read_mesh(out + "/merged_b.obj");
  EXPECT_EQ(ma.F, mb.F);  // one topology, two shapes
  ASSERT_EQ(ma.num_vertices(), mb.num_vertices());
  const TopologyReport t = analyse_topology(ma);
  EXPECT_TRUE(t.accepted);
  EXPECT_EQ(t.genus, 0);
  EXPECT_EQ(ma.num_faces(), 2 * ma.num_vertices() - 4);

  std::ifstream in(out + "/stats.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const TriMesh a = read_mesh(p("a.off")), b = read_mesh(p("b.obj"));
  EXPECT_EQ(j["a"]["vertices"], a.num_vertices());
  EXPECT_EQ(j["b"]["faces"], b.num_faces());
  EXPECT_EQ(j["merged"]["vertices"], ma.num_vertices());
  EXPECT_EQ(j["merged"]["faces"], ma.num_faces());
  EXPECT_EQ(j["merged"]["vertices"].get<int>(),
            a.num_vertices() + b.num_vertices() + j["merged"]["intersections"].get<int>());
  EXPECT_EQ(j["a"]["certificate"]["valid"], true);
  EXPECT_EQ(j["b"]["certificate"]["valid"], true);
  for (const char* k : {"maps", "overlay", "projection", "render", "total"}) EXPECT_TRUE(j["times_s"].contains(k)) << k;
  EXPECT_EQ(j["render"]["frames"], 4);
  EXPECT_EQ(j["merged"]["degeneracy_retries"], 0);
  EXPECT_EQ(j["merged"]["degeneracy_rotation_rad"], 0.0);
  // A's vertices come first in the merged mesh, at A's positions exactly.
  for (int i = 0; i < a.num_vertices(); ++i) ASSERT_EQ(ma.V.row(i), a.V.row(i)) << i;

  // The correspondence, on the meshes as morph used them (checked: faces re-oriented where needed).
  const TriMesh ca = load_and_check_mesh(p("a.off")).mesh, cb = load_and_check_mesh(p("b.obj")).mesh;
  check_correspondence_file(out + "/a_on_b.csv", ca, cb, mb, 0);
  check_correspondence_file(out + "/b_on_a.csv", cb, ca, ma, ca.num_vertices());

  // viewer.html: written when this build has the viewer template, with morph.glb and the sphere maps
  // inlined; else a note in the record says why (and what to run).
  const nlohmann::json& v = j["viewer"];
  EXPECT_TRUE(v["requested"].get<bool>());
  if (sm::viewer_template().empty()) {
    EXPECT_FALSE(v["written"].get<bool>());
    EXPECT_FALSE(fs::exists(fs::path(out) / "viewer.html"));
    EXPECT_NE(v["note"].get<std::string>().find("npm ci"), std::string::npos) << v;
  } else {
    ASSERT_TRUE(v["written"].get<bool>()) << v;
    EXPECT_EQ(v["bytes"].get<uintmax_t>(), fs::file_size(fs::path(out) / "viewer.html"));
    std::ifstream page(out + "/viewer.html", std::ios::binary);
    const std::string html((std::istreambuf_iterator<char>(page)), {});
    for (const char* glb : {"morph.glb", "sphere_a.glb", "sphere_b.glb"}) {
      std::ifstream f(fs::path(out) / glb, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(f)), {});
      EXPECT_NE(html.find('"' + sm::base64_encode(bytes) + '"'), std::string::npos) << glb << " is not inlined";
    }
    EXPECT_EQ(html.find("@SM_VIEWER_DATA@"), std::string::npos);
  }
}

TEST_F(Morph, NoViewerWritesNoPageAndReplacesAnEarlierOne) {
  const std::string out = p("out");
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + out + " --solver newton --no-render -q"), 0) << out_;
  const bool had_page = fs::exists(out + "/viewer.html");
  EXPECT_EQ(had_page, !sm::viewer_template().empty());
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + out + " --solver newton --no-render --no-viewer -q"), 0)
      << out_;
  EXPECT_FALSE(fs::exists(out + "/viewer.html")) << "a page of the earlier morph is not one of this morph";
  EXPECT_TRUE(fs::exists(out + "/morph.glb"));
  EXPECT_TRUE(fs::exists(out + "/sphere_a.glb"));
  std::ifstream in(out + "/stats.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_FALSE(j["viewer"]["requested"].get<bool>());
  EXPECT_FALSE(j["viewer"]["written"].get<bool>());
  EXPECT_EQ(j["viewer"]["note"], "");
}

// Colours and a texture through the morph: A textured (coordinates linear in position, a checker
// image), B with vertex colours linear in position; the merged meshes carry both exactly (up to the
// 17 digits written), texture_a.png and merged_a.mtl come with merged_a.obj, morph.glb has colours,
// and a texture that has gone missing is refused by name with no outputs.
TEST_F(Morph, ColoursAndTexturesAreCarriedOntoTheMergedMeshes) {
  const TriMesh a = shapes::icosphere(2);
  TriMesh b = shapes::bumpy_sphere(2, 0.2, 4);
  auto uv_of = [](const Eigen::RowVector3d& x) { return Eigen::RowVector2d(0.5 + 0.4 * x.x(), 0.5 + 0.4 * x.y()); };
  auto colour_of = [](const Eigen::RowVector3d& x) {
    return Eigen::RowVector4d(0.5 + 0.3 * x.x(), 0.5 + 0.3 * x.y(), 0.5 + 0.3 * x.z(), 1.0);
  };
  SurfaceAttributes ta, cb;
  ta.uv.resize(a.num_vertices(), 2);
  for (int i = 0; i < a.num_vertices(); ++i) ta.uv.row(i) = uv_of(a.V.row(i));
  ta.uv_faces = a.F;
  Image img;
  img.width = img.height = 32;
  img.rgba.assign(32 * 32 * 4, 255);
  for (size_t k = 0; k < img.rgba.size(); k += 4) img.rgba[k] = static_cast<std::uint8_t>((k / 4 % 32 / 4 + k / 4 / 32 / 4) % 2 * 255);
  write_png(p("checker.png"), img);
  write_mesh(p("tex.obj"), a, &ta, "checker.png");
  cb.colour.resize(b.num_vertices(), 4);
  for (int i = 0; i < b.num_vertices(); ++i) cb.colour.row(i) = colour_of(b.V.row(i) * 0.7);
  write_mesh(p("col.off"), b, &cb);

  const std::string out = p("tex_out");
  ASSERT_EQ(run("morph " + p("tex.obj") + " " + p("col.off") + " -o " + out + " --frames 3 --size 64x64 -q"), 0) << out_;
  for (const char* n : {"merged_a.obj", "merged_a.mtl", "texture_a.png", "merged_b.obj", "morph.glb"})
    EXPECT_TRUE(fs::exists(fs::path(out) / n)) << n;
  EXPECT_FALSE(fs::exists(fs::path(out) / "texture_b.png"));
  SurfaceAttributes ma, mb;
  const TriMesh merged_a = read_mesh(out + "/merged_a.obj", nullptr, &ma), merged_b = read_mesh(out + "/merged_b.obj", nullptr, &mb);
  ASSERT_TRUE(ma.has_texture());
  EXPECT_EQ(ma.texture->width, 32);
  ASSERT_TRUE(mb.has_colour());
  EXPECT_FALSE(ma.has_colour() || mb.has_uv());
  double worst_uv = 0, worst_colour = 0;
  for (Eigen::Index f = 0; f < merged_a.F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      worst_uv = std::max(worst_uv, (ma.uv.row(ma.uv_faces(f, k)) - uv_of(merged_a.V.row(merged_a.F(f, k)))).cwiseAbs().maxCoeff());
  for (int v = 0; v < merged_b.num_vertices(); ++v)
    worst_colour = std::max(worst_colour, (mb.colour.row(v) - colour_of(merged_b.V.row(v) * 0.7)).cwiseAbs().maxCoeff());
  EXPECT_LT(worst_uv, 1e-12);
  EXPECT_LT(worst_colour, 1e-12);
  std::ifstream in(out + "/stats.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_NE(j["merged"]["attributes_a"].get<std::string>().find("texture 32 x 32"), std::string::npos) << j["merged"];
  EXPECT_NE(j["merged"]["attributes_b"].get<std::string>().find("vertex colours"), std::string::npos) << j["merged"];
  std::ifstream glb(out + "/morph.glb", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(glb)), std::istreambuf_iterator<char>());
  EXPECT_NE(bytes.find("COLOR_0"), std::string::npos);

  fs::remove(p("checker.png"));
  const std::string out2 = p("tex_out2");
  EXPECT_EQ(run("morph " + p("tex.obj") + " " + p("col.off") + " -o " + out2 + " --frames 3 --size 64x64 -q"), 2) << out_;
  EXPECT_NE(out_.find("checker.png"), std::string::npos) << out_;
  EXPECT_NE(out_.find("no such file"), std::string::npos) << out_;
  expect_no_outputs(out2);
}

TEST_F(Morph, RemovesTheStagingDirectoriesOfMorphsThatNoLongerRun) {
  // A morph killed with SIGKILL leaves .morph-staging-PID behind; the next morph into DIR removes
  // it when no process has that pid, and leaves those of live processes (this test's own) alone.
  if (::kill(999999, 0) == 0 || errno != ESRCH) GTEST_SKIP() << "pid 999999 is in use here";
  const fs::path out = p("out");
  const fs::path dead = out / ".morph-staging-999999", live = out / (".morph-staging-" + std::to_string(::getpid()));
  const fs::path other = out / ".morph-staging-x1";  // not a pid: not ours to judge
  for (const fs::path& d : {dead, live, other}) {
    fs::create_directories(d);
    std::ofstream(d / "merged_a.obj") << "v 0 0 0\n";
  }
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + out.string() + " --solver newton --no-render -q"), 0)
      << out_;
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(live / "merged_a.obj"));
  EXPECT_TRUE(fs::exists(other / "merged_a.obj"));
  EXPECT_TRUE(fs::exists(out / "stats.json"));
}

TEST_F(Morph, PrecomputedMapsAreUsedAndUncertifiedOnesRefused) {
  ASSERT_EQ(run("param " + p("a.off") + " -o " + p("sa.obj") + " --solver newton -q"), 0) << out_;
  ASSERT_EQ(run("param " + p("b.obj") + " -o " + p("sb.obj") + " --solver newton -q"), 0) << out_;
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("out") + " --sphere-a " + p("sa.obj") +
                " --sphere-b " + p("sb.obj") + " --no-render -q"), 0) << out_;
  std::ifstream in(p("out/stats.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["a"]["map_source"], p("sa.obj"));
  EXPECT_FALSE(fs::exists(p("out/frames")));

  // A folded "map": A's own geometry is not on the sphere and not a valid map.
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("bad") + " --sphere-a " + p("a.off") +
                " --sphere-b " + p("sb.obj") + " --no-render -q"), 2) << out_;
  EXPECT_NE(out_.find("certified"), std::string::npos) << out_;
  expect_no_outputs(p("bad"));
  // A map of the other mesh: wrong vertex count.
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("bad") + " --sphere-a " + p("sb.obj") +
                " --no-render -q"), 2) << out_;
  EXPECT_NE(out_.find("vertices"), std::string::npos) << out_;
  expect_no_outputs(p("bad"));
}

TEST_F(Morph, BadInputsAreRefusedWithoutOutputs) {
  EXPECT_EQ(run("morph " + p("open.off") + " " + p("b.obj") + " -o " + p("o1") + " -q"), 2) << out_;
  EXPECT_NE(out_.find("open.off"), std::string::npos) << out_;
  expect_no_outputs(p("o1"));
  EXPECT_FALSE(fs::exists(p("o1"))) << "a DIR created by a failed run is removed again";
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("missing.obj") + " -o " + p("o2") + " -q"), 2) << out_;
  expect_no_outputs(p("o2"));
  // DIR whose parent does not exist, and DIR that is a file.
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("no/such/dir") + " -q"), 4) << out_;
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("a.off") + " -q"), 4) << out_;
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("o3") + " --size 10 -q"), 1) << out_;
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("o3") + " --frames 1 -q"), 1) << out_;
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("o3") + " --frames 20000 -q"), 1) << out_;
  // A bad back-end option or solver is a usage error found before any work: DIR is not even created.
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("o4") + " --solver newton --solver-option frobnicate=1 -q"), 1)
      << out_;
  EXPECT_NE(out_.find("frobnicate"), std::string::npos) << out_;
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("o4") + " --solver nosuch -q"), 1) << out_;
  EXPECT_FALSE(fs::exists(p("o4")));
  expect_no_outputs(p("o3"));
}

TEST_F(Morph, ARerunReplacesTheOutputsOfAnEarlierOne) {
  const std::string out = p("out");
  // A not-yet-existing DIR given with a trailing slash is created like any other.
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + out + "/ --solver newton --frames 3 --size 32x32 -q"), 0)
      << out_;
  ASSERT_TRUE(fs::exists(out + "/frames/frame_0002.png"));
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + out + " --solver newton --frames 2 --size 32x32 -q"), 0)
      << out_;
  EXPECT_TRUE(fs::exists(out + "/frames/frame_0001.png"));
  EXPECT_FALSE(fs::exists(out + "/frames/frame_0002.png"));  // no stale frame of the first run
}

// Landmarks: the pairs meet on the sphere (elastic mode), the stage is recorded, B's map stays
// certified; the closed-form rotation mode records its residuals too.
TEST_F(Morph, LandmarksMeetOnTheSphereAndAreRecorded) {
  std::ofstream(p("pairs.txt")) << "# vertex_of_A vertex_of_B\n0 0\n5 7   # a comment\n\n11 20\n30 41\n";
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("out") + " --landmarks " + p("pairs.txt") +
                " --no-render -q"), 0) << out_;
  std::ifstream in(p("out/stats.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  const nlohmann::json& f = j["features"];
  EXPECT_EQ(f["source"], "landmarks");
  EXPECT_EQ(f["mode"], "elastic");
  EXPECT_EQ(f["enabled"], true);
  EXPECT_EQ(f["num_pairs"], 4);
  EXPECT_EQ(f["outliers_dropped"], 0);  // landmarks are never dropped
  EXPECT_EQ(f["pairs"][1]["a"], 5);
  EXPECT_EQ(f["pairs"][1]["b"], 7);
  EXPECT_EQ(f["pairs"][1]["source"], "landmark");
  const double rotated = f["residual_rad"]["rotated"], after = f["residual_rad"]["after"];
  EXPECT_GT(rotated, 0.0);
  EXPECT_LT(after, rotated / 10) << "the pairs meet";
  EXPECT_EQ(j["b"]["certificate"]["valid"], true);
  EXPECT_GT(f["certificate_min_det"].get<double>(), 0.0);
  EXPECT_TRUE(j["times_s"].contains("features"));
  EXPECT_TRUE(fs::exists(p("out/a_on_b.csv")));

  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("rot") + " --features landmarks --landmarks " +
                p("pairs.txt") + " --feature-mode rotation --no-render -q"), 0) << out_;
  std::ifstream in2(p("rot/stats.json"));
  const nlohmann::json r = nlohmann::json::parse(in2)["features"];
  EXPECT_EQ(r["mode"], "rotation");
  EXPECT_FALSE(r.contains("solve"));
  EXPECT_DOUBLE_EQ(r["residual_rad"]["after"].get<double>(), r["residual_rad"]["rotated"].get<double>());
  EXPECT_LE(r["residual_rad"]["rotated"].get<double>(), r["residual_rad"]["before"].get<double>() + 1e-12);
}

TEST_F(Morph, AutomaticFeaturesAreRecordedOrSkippedWithANote) {
  ASSERT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("out") + " --features auto --no-render -q"), 0)
      << out_;
  std::ifstream in(p("out/stats.json"));
  const nlohmann::json f = nlohmann::json::parse(in)["features"];
  EXPECT_EQ(f["source"], "auto");
  for (const char* k : {"regions_a", "regions_b", "feature_points_a", "feature_points_b", "region_pairs", "alignment"})
    EXPECT_TRUE(f.contains(k)) << k;
  if (f["enabled"].get<bool>())
    EXPECT_LT(f["residual_rad"]["after"].get<double>(), f["residual_rad"]["rotated"].get<double>());
  else
    EXPECT_NE(f["note"].get<std::string>().find("morph without features"), std::string::npos) << f.dump();
}

TEST_F(Morph, BadLandmarkFilesAreUsageErrorsBeforeAnyWork) {
  const std::string cmd = "morph " + p("a.off") + " " + p("b.obj") + " -o " + p("o") + " --no-render -q --landmarks ";
  const int na = read_mesh(p("a.off")).num_vertices();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"0 0\n" + std::to_string(na) + " 1\n", ":2:"},   // vertex of A out of range
      {"0 0\n1 99999\n", ":2:"},                        // vertex of B out of range
      {"0 0\n0 1\n", ":2:"},                            // vertex of A twice
      {"0 3\n1 3\n", ":2:"},                            // vertex of B twice
      {"0 0 0\n", ":1:"},                                // three fields
      {"# c\nx 1\n", ":2:"},                            // not a number
      {"-1 2\n", ":1:"},                                 // negative
  };
  for (size_t k = 0; k < bad.size(); ++k) {
    const std::string file = p("bad" + std::to_string(k) + ".txt");
    std::ofstream(file) << bad[k].first;
    EXPECT_EQ(run(cmd + file), 1) << bad[k].first << out_;
    EXPECT_NE(out_.find(file + bad[k].second), std::string::npos) << out_;
    expect_no_outputs(p("o"));
  }
  std::ofstream(p("one.txt")) << "0 0\n";  // the rotation mode needs two pairs
  EXPECT_EQ(run(cmd + p("one.txt") + " --feature-mode rotation"), 1) << out_;
  EXPECT_NE(out_.find("at least 2"), std::string::npos) << out_;
  EXPECT_EQ(run(cmd + p("missing.txt")), 1) << out_;
  EXPECT_EQ(run(cmd + p("one.txt") + " --features auto"), 1) << out_;  // --landmarks needs landmarks|both
  EXPECT_EQ(run("morph " + p("a.off") + " " + p("b.obj") + " -o " + p("o") + " --features both -q"), 1) << out_;
  expect_no_outputs(p("o"));
  EXPECT_FALSE(fs::exists(p("o"))) << "no DIR left by a refused request";
}

}  // namespace
