// Levels of detail (sm::decimate_to_vertices), Loop subdivision (sm::loop_subdivide) and the experiments runner (sm_experiment) as a
// batch system meets it: sharding, records, merge, refusals without output.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "decimate.hpp"
#include "errors.hpp"
#include "shapes.hpp"
#include "topology.hpp"
#include "program_test.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sm;

TEST(Decimate, HitsTargetAndKeepsGenusZero) {
  const TriMesh ico = shapes::icosphere(4);  // 2562 V
  for (int target : {500, 1000}) {
    DecimateOptions o;
    o.target_vertices = target;
    const DecimateResult r = decimate_to_vertices(ico, o);
    EXPECT_LE(std::abs(r.mesh.num_vertices() - target), 0.03 * target) << target;
    const TopologyReport t = analyse_topology(r.mesh);
    EXPECT_TRUE(t.accepted) << target;
    EXPECT_EQ(t.genus, 0);
    EXPECT_EQ(t.boundary_edges, 0);
    EXPECT_EQ(r.mesh.num_faces(), 2 * r.mesh.num_vertices() - 4);  // closed genus 0: F = 2V - 4
    EXPECT_TRUE(t.outward);
    EXPECT_EQ(r.collapses, ico.num_vertices() - r.mesh.num_vertices());
  }
}

TEST(Decimate, BumpyMeshToExactCount) {
  const TriMesh b = shapes::bumpy_sphere(3, 0.3, 7u);  // 642 V
  DecimateOptions o;
  o.target_vertices = 200;
  const DecimateResult r = decimate_to_vertices(b, o);
  EXPECT_LE(std::abs(r.mesh.num_vertices() - 200), 6);
  EXPECT_EQ(analyse_topology(r.mesh).genus, 0);
}

TEST(Decimate, RefusesBadTargets) {
  const TriMesh ico = shapes::icosphere(2);
  DecimateOptions o;
  o.target_vertices = ico.num_vertices() + 1;
  EXPECT_THROW(decimate_to_vertices(ico, o), InputError);
  o.target_vertices = 3;
  EXPECT_THROW(decimate_to_vertices(ico, o), InputError);
}

TEST(LoopSubdivide, QuadruplesFacesKeepsGenusZeroAndShape) {
  const TriMesh b = shapes::bumpy_sphere(2, 0.3, 7u);  // 162 V, 320 F
  for (int k : {1, 2}) {
    const TriMesh s = loop_subdivide(b, k);
    const int E = 3 * b.num_faces() / 2;
    if (k == 1) {
      EXPECT_EQ(s.num_vertices(), b.num_vertices() + E);
    }
    EXPECT_EQ(s.num_faces(), b.num_faces() << (2 * k));
    const TopologyReport t = analyse_topology(s);
    EXPECT_TRUE(t.accepted) << k;
    EXPECT_EQ(t.genus, 0);
    EXPECT_TRUE(t.outward);
    // Loop's rules only smooth: every new vertex lies within the input's bounding box
    for (int d = 0; d < 3; ++d) {
      EXPECT_GE(s.V.col(d).minCoeff(), b.V.col(d).minCoeff() - 1e-12);
      EXPECT_LE(s.V.col(d).maxCoeff(), b.V.col(d).maxCoeff() + 1e-12);
    }
  }
  EXPECT_EQ(loop_subdivide(b, 0).num_vertices(), b.num_vertices());
  EXPECT_THROW(loop_subdivide(b, -1), InputError);
  EXPECT_THROW(loop_subdivide(b, 6), InputError);
  TriMesh open = b;
  open.F.conservativeResize(open.F.rows() - 1, 3);  // a hole: not closed
  EXPECT_THROW(loop_subdivide(open, 1), InputError);
}

class Runner : public sm::testing::ProgramTest {
 protected:
  Runner() : ProgramTest(SM_EXPERIMENT, "sm_test_experiment_") {}
  void write(const std::string& name, const std::string& text) { std::ofstream(p(name)) << text; }
  std::vector<std::string> listed() const {  // "INDEX KEY" lines of --list
    std::vector<std::string> keys;
    std::istringstream in(out_);
    std::string idx, key;
    while (in >> idx >> key) keys.push_back(idx + " " + key);
    return keys;
  }
};

const char* kTiny = R"({
  "name": "tiny",
  "meshes": ["gen:icosphere:1", "gen:bumpy:2"],
  "inits": ["laplace", "barycentric"],
  "solvers": ["none", "newton"],
  "time_limit_s": 20
})";

TEST_F(Runner, ShardsPartitionTheMatrix) {
  write("tiny.json", R"({"name": "tiny", "meshes": ["gen:icosphere:1", "gen:bumpy:2", "gen:icosphere:2"],
    "inits": ["laplace", "barycentric", "tutte"], "solvers": ["none", "newton"],
    "constraints": ["per-face", "paper"], "repeats": 2})");
  ASSERT_EQ(run(p("tiny.json") + " --list"), 0) << out_;
  const std::vector<std::string> all = listed();
  ASSERT_EQ(all.size(), 3u * 3 * 2 * 2 * 2);
  EXPECT_EQ(std::set<std::string>(all.begin(), all.end()).size(), all.size());
  for (int n : {1, 2, 3, 7}) {
    std::multiset<std::string> covered;
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(run(p("tiny.json") + " --list --shard " + std::to_string(i) + "/" + std::to_string(n)), 0) << out_;
      for (const auto& k : listed()) covered.insert(k);
    }
    EXPECT_EQ(covered, std::multiset<std::string>(all.begin(), all.end())) << "N = " << n;
  }
  EXPECT_EQ(run(p("tiny.json") + " --list --shard 3/3"), 1);
  EXPECT_EQ(run(p("tiny.json") + " --list --shard x"), 1);
}

TEST_F(Runner, RunsShardsAndMergesTheUnion) {
  write("tiny.json", kTiny);
  const std::string out = p("records");
  ASSERT_EQ(run(p("tiny.json") + " --out " + out + " --shard 0/2"), 0) << out_;
  ASSERT_EQ(run(p("tiny.json") + " --out " + out + " --shard 1/2"), 0) << out_;
  std::vector<fs::path> recs;
  for (const auto& e : fs::directory_iterator(fs::path(out) / "tiny")) recs.push_back(e.path());
  ASSERT_EQ(recs.size(), 8u);  // 2 meshes x 2 inits x 2 solvers
  std::ifstream in(recs.front());
  const nlohmann::json r = nlohmann::json::parse(in);
  for (const char* k : {"run_key", "run_index", "experiment", "model", "vertices", "faces", "constraints", "iterations",
                        "time_total_s", "valid", "load_average_before", "identity", "shard"})
    EXPECT_TRUE(r.contains(k)) << k;
  EXPECT_EQ(recs.front().stem().string(), r["run_key"].get<std::string>());

  // Merging the folder twice counts each record once.
  ASSERT_EQ(run("merge " + out + "/tiny " + out + " --csv " + p("t.csv") + " --md " + p("t.md") + " --fit"), 0) << out_;
  std::ifstream csv(p("t.csv"));
  std::string header, line;
  ASSERT_TRUE(std::getline(csv, header));
  std::vector<std::string> cols;
  {
    std::stringstream hs(header);
    std::string c;
    while (std::getline(hs, c, ',')) cols.push_back(c);
  }
  for (const char* c : {"model", "init", "solver", "V", "F", "C", "iterations", "time_s", "valid"})
    EXPECT_NE(std::find(cols.begin(), cols.end(), c), cols.end()) << c;
  int rows = 0;
  std::map<std::string, int> by_solver;
  const size_t solver_col = std::find(cols.begin(), cols.end(), "solver") - cols.begin();
  while (std::getline(csv, line)) {
    ++rows;
    std::stringstream ls(line);
    std::string c;
    std::vector<std::string> cells;
    while (std::getline(ls, c, ',')) cells.push_back(c);
    EXPECT_GE(cells.size(), cols.size() - 1) << line;  // a trailing empty cell may be dropped
    if (cells.size() > solver_col) by_solver[cells[solver_col]]++;
  }
  EXPECT_EQ(rows, 8);
  EXPECT_EQ(by_solver["none"], 4);
  EXPECT_EQ(by_solver["newton"], 4);
  std::ifstream md(p("t.md"));
  const std::string mds((std::istreambuf_iterator<char>(md)), {});
  EXPECT_NE(mds.find("Laplacian vs barycentric"), std::string::npos);
  EXPECT_NE(mds.find("Scaling against |V|"), std::string::npos);
}

TEST_F(Runner, RefusesBadDeclarationsWritingNothing) {
  const std::string out = p("records");
  struct Case {
    std::string name, text, expect;
  };
  const std::vector<Case> cases = {
      {"solver.json", R"({"name": "bad", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["frob"]})",
       "unknown or not compiled-in solver 'frob'"},
      {"field.json",
       R"({"name": "bad", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "colour": 1})",
       "unknown field 'colour'"},
      {"meshfield.json",
       R"({"name": "bad", "meshes": [{"file": "gen:icosphere:1", "lod": 3}], "inits": ["laplace"], "solvers": ["none"]})",
       "unknown field 'lod'"},
      {"mesh.json",
       R"({"name": "bad", "data_dir": ".", "meshes": ["no-such-mesh.obj"], "inits": ["laplace"], "solvers": ["none"]})",
       "mesh no-such-mesh.obj not found"},
      {"gen.json", R"({"name": "bad", "meshes": ["gen:torus:2"], "inits": ["laplace"], "solvers": ["none"]})",
       "gen:torus:2"},
      {"init.json", R"({"name": "bad", "meshes": ["gen:icosphere:1"], "inits": ["magic"], "solvers": ["none"]})",
       "magic"},
      {"option.json",
       R"({"name": "bad", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": [{"name": "newton", "options": {"no_such_option": 1}}]})",
       "no_such_option"},
      {"lod.json",
       R"({"name": "bad", "meshes": [{"file": "gen:icosphere:1", "target_vertices": 500}], "inits": ["laplace"], "solvers": ["none"]})",
       "target_vertices 500"},
      {"notjson.json", "{ nope", "not JSON"},
  };
  for (const Case& c : cases) {
    write(c.name, c.text);
    EXPECT_EQ(run(p(c.name) + " --out " + out), 2) << c.name << ": " << out_;
    EXPECT_NE(out_.find(p(c.name)), std::string::npos) << c.name << " not named: " << out_;
    EXPECT_NE(out_.find(c.expect), std::string::npos) << c.name << ": " << out_;
    EXPECT_FALSE(fs::exists(out)) << c.name << " wrote output";
  }
  // A missing data folder (only when a file mesh is declared) is its own refusal.
  write("nodata.json", R"({"name": "bad", "data_dir": "/nonexistent/meshes", "meshes": ["x.obj"], "inits": ["laplace"],
    "solvers": ["none"]})");
  EXPECT_EQ(run(p("nodata.json") + " --out " + out), 3) << out_;
  EXPECT_NE(out_.find("/nonexistent/meshes"), std::string::npos) << out_;
  EXPECT_FALSE(fs::exists(out));
}

TEST(SharedDeclarations, CheckAgainstSharedMeshes) {
  const fs::path data = fs::path(SM_SOURCE_DIR) / "../shared/data/meshes";
  if (!fs::is_directory(data))
    GTEST_SKIP() << "SKIPPED LOUDLY: " << data.string()
                 << " is missing, so the table declarations cannot be checked against the shared meshes";
  // table2 only: one mesh file and four decimations keep this fast (table1 decimates frog-9555).
  for (const char* decl : {"table2.json"}) {
    const std::string path = std::string(SM_SOURCE_DIR) + "/experiments/tables/" + decl;
    const std::string cmd = std::string(SM_EXPERIMENT) + " " + path + " --check > /dev/null 2>&1";
    const int st = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << decl;
  }
}

}  // namespace
