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
  /// Runs a declaration with --out p("records"); returns the records' folder.
  std::string make_records(const std::string& name, const std::string& decl) {
    write(name + ".json", decl);
    EXPECT_EQ(run(p(name + ".json") + " --out " + p("records")), 0) << out_;
    return p("records");
  }
  std::string read(const std::string& path) const {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  }
  /// The files in the scratch directory whose name contains part.
  std::vector<std::string> named(const std::string& part) const {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir_))
      if (e.path().filename().string().find(part) != std::string::npos) v.push_back(e.path().filename().string());
    return v;
  }
  std::vector<std::string> listed() const {  // "INDEX KEY" lines of --list
    std::vector<std::string> keys;
    std::istringstream in(out_);
    std::string idx, key;
    while (in >> idx >> key) keys.push_back(idx + " " + key);
    return keys;
  }
};

/// RFC 4180 records: quoted fields may hold commas, doubled quotes and line breaks.
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, any = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') field += '"', ++i;
      else if (c == '"') quoted = false;
      else field += c;
    } else if (c == '"') {
      quoted = any = true;
    } else if (c == ',') {
      row.push_back(field), field.clear();
    } else if (c == '\n') {
      row.push_back(field), field.clear();
      rows.push_back(row), row.clear();
    } else {
      field += c, any = true;
    }
  }
  if (any && (!field.empty() || !row.empty())) row.push_back(field), rows.push_back(row);
  return rows;
}

/// One fast run (the initial map only) per declaration.
const char* kOne = R"({"name": "one", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"]})";

/// Changes the working directory for a scope (a test that needs relative output names).
struct InDirectory {
  explicit InDirectory(const fs::path& d) : old(fs::current_path()) { fs::current_path(d); }
  ~InDirectory() { fs::current_path(old); }
  fs::path old;
};

bool have_gnuplot() { return std::system("gnuplot --version > /dev/null 2>&1") == 0; }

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

TEST_F(Runner, ListJsonGivesTheRunsWithTheirMeshSizes) {  // for workflow engines
  write("tiny.json", kTiny);
  ASSERT_EQ(run(p("tiny.json") + " --list"), 0) << out_;
  const std::vector<std::string> keys = listed();
  ASSERT_EQ(run(p("tiny.json") + " --list-json --shard 1/2"), 0) << out_;
  const nlohmann::json j = nlohmann::json::parse(out_);
  EXPECT_EQ(j.at("name"), "tiny");
  EXPECT_EQ(j.at("time_limit_s"), 20);
  ASSERT_EQ(j.at("runs").size(), keys.size() / 2);
  for (const auto& r : j.at("runs")) {
    const int index = r.at("index");
    EXPECT_EQ(index % 2, 1);
    EXPECT_EQ(std::to_string(index) + " " + r.at("key").get<std::string>(), keys.at(index));
    const std::string mesh = r.at("mesh");
    EXPECT_EQ(r.at("vertices"), mesh == "gen:icosphere:1" ? 42 : 162) << mesh;
    EXPECT_EQ(r.at("faces"), 2 * r.at("vertices").get<int>() - 4);
    for (const char* k : {"solver", "init", "constraints", "repeat"}) EXPECT_TRUE(r.contains(k)) << k;
  }
  EXPECT_TRUE(named("records").empty());  // nothing run, nothing written
  write("bad.json", R"({"name": "bad", "meshes": ["no-such-mesh.off"], "inits": ["laplace"], "solvers": ["none"],
    "data_dir": ")" + dir_.string() + R"("})");
  EXPECT_EQ(run(p("bad.json") + " --list-json"), 2) << out_;
}

TEST_F(Runner, LoopSubdividedMeshesAndPeakMemoryInTheRecords) {  // what bench_newton's --loop gave
  const std::string recs = make_records("loop", R"({"name": "loop", "meshes": [{"file": "gen:bumpy:1", "loop": 2},
    {"file": "gen:bumpy:2", "target_vertices": 100, "loop": 1}], "inits": ["laplace"], "solvers": ["newton"]})");
  const nlohmann::json a = nlohmann::json::parse(read(recs + "/loop/gen-bumpy-1-loop2__laplace__newton__per-face__r0.json"));
  EXPECT_EQ(a.at("vertices"), (42 - 2) * 16 + 2);  // each Loop step: |V| -> |V| + |E| = 4 |V| - 6
  EXPECT_EQ(a.at("loop").at("levels"), 2);
  EXPECT_EQ(a.at("loop").at("source_vertices"), 42);
  EXPECT_EQ(a.at("model"), "gen:bumpy:1-loop2");
  EXPECT_TRUE(a.at("valid").get<bool>());
  EXPECT_GT(a.at("peak_rss_mib").get<double>(), 1.0);
  const nlohmann::json b = nlohmann::json::parse(read(recs + "/loop/gen-bumpy-2-lod100-loop1__laplace__newton__per-face__r0.json"));
  EXPECT_EQ(b.at("lod").at("vertices"), 100);
  EXPECT_EQ(b.at("vertices"), 4 * 100 - 6);
  write("loop5.json", R"({"name": "x", "meshes": [{"file": "gen:bumpy:1", "loop": 5}], "inits": ["laplace"],
    "solvers": ["none"]})");
  EXPECT_EQ(run(p("loop5.json") + " --check"), 2) << out_;
  EXPECT_NE(out_.find("field 'loop' of mesh gen:bumpy:1 must be an integer in [0, 4], got 5"), std::string::npos) << out_;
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
  const auto table = parse_csv(read(p("t.csv")));
  ASSERT_FALSE(table.empty());
  const std::vector<std::string>& cols = table.front();
  for (const char* c : {"model", "init", "solver", "V", "F", "C", "iterations", "time_s", "valid"})
    EXPECT_NE(std::find(cols.begin(), cols.end(), c), cols.end()) << c;
  std::map<std::string, int> by_solver;
  const size_t solver_col = std::find(cols.begin(), cols.end(), "solver") - cols.begin();
  for (size_t k = 1; k < table.size(); ++k) {
    EXPECT_EQ(table[k].size(), cols.size()) << "row " << k;
    if (table[k].size() > solver_col) by_solver[table[k][solver_col]]++;
  }
  EXPECT_EQ(table.size(), 9u);  // header + 8 runs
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
      // The whole file is one object: nothing after it, no key twice in any object.
      {"trailing.json", std::string(kOne) + " junk", "not JSON"},
      {"trailing2.json", std::string(kOne) + " {}", "not JSON"},
      {"twice.json", R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "name": "b"})",
       "key 'name' appears twice"},
      {"twice2.json",
       R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "target_vertices": 40, "target_vertices": 30}], "inits": ["laplace"], "solvers": ["none"]})",
       "key 'target_vertices' appears twice"},
      // Integer fields: no fraction, no float spelling, within int (the message gives the range).
      {"frac.json",
       R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "target_vertices": 30.5}], "inits": ["laplace"], "solvers": ["none"]})",
       "field 'target_vertices' of mesh gen:icosphere:1 must be an integer in [4, 2147483647], got 30.5"},
      {"repeats.json", R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "repeats": 1.5})",
       "field 'repeats' must be an integer in [1, 2147483647], got 1.5"},
      {"repeats2.json", R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "repeats": 3000000000})",
       "field 'repeats' must be an integer in [1, 2147483647], got 3000000000"},
      {"repeats3.json", R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "repeats": 0})",
       "field 'repeats' must be an integer in [1, 2147483647], got 0"},
      {"iters.json", R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "max_iterations": 1e3})",
       "field 'max_iterations' must be an integer in [1, 2147483647], got 1000.0"},
      {"matrix.json", R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "repeats": 2000000})",
       "more than 1000000"},
      {"limit.json", R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "time_limit_s": "10"})",
       "field 'time_limit_s' must be a number of seconds in [0, 1e9], got a string"},
      // A wrong type names the field.
      {"descr.json", R"({"name": "a", "description": 3, "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"]})",
       "field 'description' must be a string, got a number"},
      {"modelname.json", R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "name": ["x"]}], "inits": ["laplace"], "solvers": ["none"]})",
       "field 'name' of mesh gen:icosphere:1 must be a string, got an array"},
      {"initentry.json", R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": [1], "solvers": ["none"]})",
       "every entry of 'inits' must be a string, got a number"},
      // The paper's numbers, checked as merge reads them.
      {"paper1.json",
       R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "paper": {"laplace": 3}}], "inits": ["laplace"], "solvers": ["none"]})",
       "'paper': 'laplace' must be an object of iterations, time_s, V, F, C, got a number"},
      {"paper2.json",
       R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "paper": {"magic": {"iterations": 3}}}], "inits": ["laplace"], "solvers": ["none"]})",
       "unknown initial map method 'magic'"},
      {"paper3.json",
       R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "paper": {"laplace": {"iterations": "36"}}}], "inits": ["laplace"], "solvers": ["none"]})",
       "'laplace.iterations' must be a number >= 0, got a string"},
      {"paper4.json",
       R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "paper": {"laplace": {"time": 1}}}], "inits": ["laplace"], "solvers": ["none"]})",
       "unknown field 'time' in 'laplace'"},
      {"paper5.json",
       R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "paper": [1]}], "inits": ["laplace"], "solvers": ["none"]})",
       "'paper' must be an object"},
      // The fields bench_newton's options became.
      {"objective.json",
       R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "objective": "dirichlet"})",
       "objective must be paper or distortion, not 'dirichlet'"},
      {"shared.json",
       R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "shared_start": "yes"})",
       "field 'shared_start' must be true or false, got a string"},
      {"unfold.json",
       R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["none"], "local_unfold": 1})",
       "field 'local_unfold' must be true or false, got a number"},
      {"solverlimit.json",
       R"({"name": "a", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": [{"name": "none", "time_limit_s": -1}]})",
       "field 'time_limit_s' of solver none must be a number of seconds in [0, 1e9], got -1"},
  };
  for (const Case& c : cases) {
    write(c.name, c.text);
    for (const char* mode : {"", " --check"}) {
      EXPECT_EQ(run(p(c.name) + " --out " + out + mode), 2) << c.name << mode << ": " << out_;
      EXPECT_NE(out_.find(p(c.name)), std::string::npos) << c.name << " not named: " << out_;
      EXPECT_NE(out_.find(c.expect), std::string::npos) << c.name << mode << ": " << out_;
      EXPECT_EQ(out_.find("unknown field ''"), std::string::npos) << c.name << ": " << out_;
      EXPECT_FALSE(fs::exists(out)) << c.name << " wrote output";
    }
  }
  // A declaration as the tables write it (the paper's numbers included) passes.
  write("paperok.json", R"({"name": "a", "meshes": [{"file": "gen:icosphere:1", "paper": {"laplace": {"V": 42, "F": 80,
    "C": 240, "iterations": 36, "time_s": 10.9}}}], "inits": ["laplace"], "solvers": ["none"]})");
  EXPECT_EQ(run(p("paperok.json") + " --check"), 0) << out_;
  // --time-limit is a finite number.
  write("one.json", kOne);
  for (const char* v : {"inf", "nan", "1e999", "-1", "0x10", "ten"}) {
    EXPECT_EQ(run(p("one.json") + " --time-limit " + v + " --out " + out), 1) << v << ": " << out_;
    EXPECT_NE(out_.find("--time-limit expects a number in [0, 1e+09]"), std::string::npos) << v << ": " << out_;
    EXPECT_NE(out_.find(std::string("got '") + v + "'"), std::string::npos) << v << ": " << out_;
  }
  EXPECT_FALSE(fs::exists(out));
  // A missing data folder (only when a file mesh is declared) is its own refusal.
  write("nodata.json", R"({"name": "bad", "data_dir": "/nonexistent/meshes", "meshes": ["x.obj"], "inits": ["laplace"],
    "solvers": ["none"]})");
  EXPECT_EQ(run(p("nodata.json") + " --out " + out), 3) << out_;
  EXPECT_NE(out_.find("/nonexistent/meshes"), std::string::npos) << out_;
  EXPECT_FALSE(fs::exists(out));
}

// Tables 1-2's Suzanne LOD1 from the barycentric start (issue 16): a folded start, given to the
// back-ends that can take it (allow_invalid_start), recorded and marked in the tables; --only
// reruns chosen rows.
TEST_F(Runner, AllowInvalidStartAndOnly) {
  // gen:tube:4 (50 V): its barycentric map folds (min det -4e-7)
  const char* decl = R"({"name": "folded", "meshes": ["gen:tube:4"], "inits": ["barycentric"],
    "solvers": [{"name": "ipopt", "allow_invalid_start": true}, "newton"]})";
  write("folded.json", decl);
  ASSERT_EQ(run(p("folded.json") + " --list"), 0) << out_;
  EXPECT_EQ(listed(), (std::vector<std::string>{"0 gen-tube-4__barycentric__ipopt__per-face__r0",
                                                "1 gen-tube-4__barycentric__newton__per-face__r0"}));  // label unchanged
  // --only: a key of the matrix, else refused before anything runs
  EXPECT_EQ(run(p("folded.json") + " --out " + p("only") + " --only gen-tube-4__barycentric__ipopt"), 2) << out_;
  EXPECT_NE(out_.find("no run of the matrix has this key"), std::string::npos) << out_;
  EXPECT_FALSE(fs::exists(p("only")));
  ASSERT_EQ(run(p("folded.json") + " --out " + p("only") + " --only gen-tube-4__barycentric__newton__per-face__r0"), 0)
      << out_;
  EXPECT_EQ(std::distance(fs::directory_iterator(p("only/folded")), fs::directory_iterator()), 1);
  EXPECT_TRUE(fs::exists(p("only/folded/gen-tube-4__barycentric__newton__per-face__r0.json")));

  const std::string recs = make_records("folded", decl);
  const nlohmann::json ip = nlohmann::json::parse(read(recs + "/folded/gen-tube-4__barycentric__ipopt__per-face__r0.json"));
  EXPECT_FALSE(ip["init_valid"].get<bool>());
  EXPECT_TRUE(ip["allow_invalid_start"].get<bool>());
  EXPECT_TRUE(ip["started_from_invalid"].get<bool>());
  EXPECT_TRUE(ip["valid"].get<bool>()) << ip["solver_message"];
  EXPECT_GT(ip["iterations"].get<int>(), 0);
  const nlohmann::json nw = nlohmann::json::parse(read(recs + "/folded/gen-tube-4__barycentric__newton__per-face__r0.json"));
  EXPECT_EQ(nw["status"], "invalid_start");
  EXPECT_FALSE(nw["started_from_invalid"].get<bool>());
  ASSERT_EQ(run("merge " + recs + "/folded --csv " + p("f.csv") + " --md " + p("f.md")), 0) << out_;
  EXPECT_NE(read(p("f.md")).find("| converged (folded start) |"), std::string::npos) << read(p("f.md"));
  EXPECT_NE(read(p("f.csv")).find(",started_from_invalid\n"), std::string::npos);

  // Only for a back-end that can take it, and only true or false.
  write("bad1.json", R"({"name": "b", "meshes": ["gen:tube:4"], "inits": ["barycentric"],
    "solvers": [{"name": "newton", "allow_invalid_start": true}]})");
  EXPECT_EQ(run(p("bad1.json") + " --check"), 2) << out_;
  EXPECT_NE(out_.find("cannot start from a map that is not valid"), std::string::npos) << out_;
  write("bad2.json", R"({"name": "b", "meshes": ["gen:tube:4"], "inits": ["barycentric"],
    "solvers": [{"name": "ipopt", "allow_invalid_start": 1}]})");
  EXPECT_EQ(run(p("bad2.json") + " --check"), 2) << out_;
  EXPECT_NE(out_.find("field 'allow_invalid_start' of solver ipopt must be true or false, got a number"),
            std::string::npos)
      << out_;
}

// What bench_newton and sm_time_param did alone, as declaration fields: one start for every solver
// of a mesh (shared_start), unfold_locally of it (local_unfold), the distortion objective, a
// solver's own time limit.
TEST_F(Runner, SharedStartLocalUnfoldObjectiveAndSolverLimits) {
  const char* decl = R"({"name": "shared", "meshes": ["gen:bumpy:2"], "inits": ["laplace"],
    "solvers": ["newton", "none", {"name": "ipopt", "time_limit_s": 30}], "time_limit_s": 20,
    "shared_start": true, "local_unfold": true, "objective": "distortion"})";
  const std::string recs = make_records("shared", decl);
  std::map<std::string, nlohmann::json> by;
  for (const char* s : {"newton", "none", "ipopt"})
    by[s] = nlohmann::json::parse(read(recs + "/shared/gen-bumpy-2__laplace__" + s + "__per-face__r0.json"));
  for (const auto& [s, r] : by) {
    EXPECT_TRUE(r.at("shared_start").get<bool>()) << s;
    EXPECT_NE(r.at("local_unfold").get<std::string>().find("unfolded locally"), std::string::npos) << s << r;
    EXPECT_EQ(r.at("objective_definition").at("kind"), "distortion") << s;
    EXPECT_EQ(r.at("init_requested"), "laplace") << s;
    EXPECT_EQ(r.at("init"), "laplace") << s;
    EXPECT_TRUE(r.at("valid").get<bool>()) << s << r.at("solver_message");
    // every solver from the one start (made once: its measured time the same to the bit), which
    // none returns as it is
    EXPECT_EQ(r.at("init_attempts").at(0).at("time_s"), by.at("none").at("init_attempts").at(0).at("time_s")) << s;
    EXPECT_EQ(r.at("initial_objective").get<double>(), by.at("none").at("objective").get<double>()) << s;
    EXPECT_GT(r.at("time_init_s").get<double>(), 0) << s;  // the shared start's time, in every record
  }
  EXPECT_EQ(by.at("newton").at("time_limit_s"), 20);
  EXPECT_EQ(by.at("ipopt").at("time_limit_s"), 30);
  EXPECT_EQ(by.at("ipopt").at("options").at("time_limit_s"), 30);
  // --time-limit overrides the declaration's and every solver's
  ASSERT_EQ(run(p("shared.json") + " --list-json"), 0) << out_;
  for (const auto& r : nlohmann::json::parse(out_).at("runs"))
    EXPECT_EQ(r.at("time_limit_s"), r.at("solver") == "ipopt" ? 30 : 20) << r;
  ASSERT_EQ(run(p("shared.json") + " --list-json --time-limit 5"), 0) << out_;
  for (const auto& r : nlohmann::json::parse(out_).at("runs")) EXPECT_EQ(r.at("time_limit_s"), 5) << r;

  // A shared start that is not a valid map: every run of it recorded as invalid_start (sm_experiment
  // records such runs; bench_newton leaves the mesh out).
  const std::string bad = make_records("nostart", R"({"name": "nostart", "meshes": ["gen:tube:12"],
    "inits": ["laplace"], "solvers": ["newton", "none"], "shared_start": true})");
  for (const char* s : {"newton", "none"}) {
    const nlohmann::json r =
        nlohmann::json::parse(read(bad + "/nostart/gen-tube-12__laplace__" + std::string(s) + "__per-face__r0.json"));
    EXPECT_EQ(r.at("status"), "invalid_start") << s;
    EXPECT_FALSE(r.at("init_valid").get<bool>()) << s;
    EXPECT_EQ(r.at("local_unfold"), "off") << s;
  }
}

// The distortion objective only for solvers that solve it (nlopt does not, where it is built).
TEST_F(Runner, ObjectiveDistortionOnlyForSolversThatSolveIt) {
  write("d.json", R"({"name": "d", "meshes": ["gen:icosphere:1"], "inits": ["laplace"], "solvers": ["nlopt"],
    "objective": "distortion"})");
  EXPECT_EQ(run(p("d.json") + " --check"), 2) << out_;
  if (out_.find("unknown or not compiled-in solver 'nlopt'") != std::string::npos) GTEST_SKIP() << "no nlopt: " << out_;
  EXPECT_NE(out_.find("solver nlopt: objective distortion, but the nlopt back-end does not solve it"),
            std::string::npos)
      << out_;
  EXPECT_NE(out_.find(p("d.json")), std::string::npos) << out_;
}

TEST_F(Runner, HelpAndDefaultOut) {
  ASSERT_EQ(run("--help"), 0) << out_;
  EXPECT_NE(out_.find("usage: sm_experiment"), std::string::npos) << out_;
  EXPECT_NE(out_.find("default: the source tree's results/experiments"), std::string::npos) << out_;
  ASSERT_EQ(run("merge --help"), 0) << out_;
  EXPECT_NE(out_.find("sm_experiment merge DIR..."), std::string::npos) << out_;
  EXPECT_EQ(run("merge"), 1) << out_;
}

TEST_F(Runner, SkipExistingRerunsARecordThatIsNot) {
  const std::string recs = make_records("one", kOne);
  const fs::path rec = fs::path(recs) / "one" / "gen-icosphere-1__laplace__none__per-face__r0.json";
  ASSERT_TRUE(fs::exists(rec)) << out_;
  const std::string good = read(rec.string());
  // A record of the run: left as it is.
  ASSERT_EQ(run(p("one.json") + " --out " + recs + " --skip-existing"), 0) << out_;
  EXPECT_NE(out_.find("record exists, skipped"), std::string::npos) << out_;
  EXPECT_EQ(read(rec.string()), good);
  // Cut short, JSON that is no record, a record of another run: run again, and said so.
  for (const std::string& bad : {good.substr(0, good.size() / 2), std::string("{}"), std::string("[1, 2]"),
                                 std::string(good) + " junk"}) {
    std::ofstream(rec) << bad;
    ASSERT_EQ(run(p("one.json") + " --out " + recs + " --skip-existing"), 0) << out_;
    EXPECT_NE(out_.find("is not a usable run record"), std::string::npos) << out_;
    EXPECT_NE(out_.find("run again"), std::string::npos) << out_;
    EXPECT_EQ(out_.find("skipped"), std::string::npos) << out_;
    const nlohmann::json r = nlohmann::json::parse(read(rec.string()));
    EXPECT_EQ(r.at("run_key"), "gen-icosphere-1__laplace__none__per-face__r0");
  }
  nlohmann::json other = nlohmann::json::parse(good);
  other["run_key"] = "something-else";
  std::ofstream(rec) << other.dump();
  ASSERT_EQ(run(p("one.json") + " --out " + recs + " --skip-existing"), 0) << out_;
  EXPECT_NE(out_.find("its run_key is \"something-else\""), std::string::npos) << out_;
}

TEST_F(Runner, MergeQuotesCsvFields) {
  const std::string recs = make_records(
      "fox", R"({"name": "fox", "meshes": [{"file": "gen:icosphere:1", "name": "Fox, \"small\" | x"}],
        "inits": ["laplace", "tutte"], "solvers": ["none"]})");
  ASSERT_EQ(run("merge " + recs + " --csv " + p("f.csv")), 0) << out_;
  const std::string text = read(p("f.csv"));
  EXPECT_NE(text.find("\"Fox, \"\"small\"\" | x\""), std::string::npos) << text;
  const auto table = parse_csv(text);
  ASSERT_EQ(table.size(), 3u) << text;
  const size_t model = std::find(table[0].begin(), table[0].end(), "model") - table[0].begin();
  ASSERT_LT(model, table[0].size());
  for (size_t k = 1; k < table.size(); ++k) {
    ASSERT_EQ(table[k].size(), table[0].size()) << text;
    EXPECT_EQ(table[k][model], "Fox, \"small\" | x");
  }
  // In the Markdown tables the '|' is escaped, so the row keeps its cells.
  ASSERT_EQ(run("merge " + recs + " --md " + p("f.md")), 0) << out_;
  EXPECT_NE(read(p("f.md")).find("| Fox, \"small\" \\| x | laplace | none |"), std::string::npos) << read(p("f.md"));
}

TEST_F(Runner, MergeRefusesBadArgumentsAndOutputs) {
  const std::string recs = make_records("one", kOne);
  const std::string rec = recs + "/one/gen-icosphere-1__laplace__none__per-face__r0.json";
  const std::string rec_text = read(rec);
  // Unknown constraint mode, an empty folder, a folder of no records under the filter.
  EXPECT_EQ(run("merge " + recs + " --csv " + p("a.csv") + " --constraints bogus"), 1) << out_;
  EXPECT_NE(out_.find("bogus"), std::string::npos) << out_;
  fs::create_directories(p("empty"));
  EXPECT_EQ(run("merge " + p("empty") + " --csv " + p("a.csv")), 2) << out_;
  EXPECT_NE(out_.find("no run records in " + p("empty")), std::string::npos) << out_;
  EXPECT_EQ(run("merge " + recs + " --csv " + p("a.csv") + " --constraints paper"), 2) << out_;
  EXPECT_NE(out_.find("no run records with constraints paper in " + recs), std::string::npos) << out_;
  EXPECT_FALSE(fs::exists(p("a.csv")));

  // Outputs: one file twice, an input record, an input folder: usage errors, nothing written.
  std::ofstream(p("old.md")) << "old md";
  EXPECT_EQ(run("merge " + recs + " --csv " + p("same") + " --md " + p("same")), 1) << out_;
  EXPECT_NE(out_.find("are the same file"), std::string::npos) << out_;
  EXPECT_EQ(run("merge " + recs + " --csv " + p("x.png.dat") + " --plot " + p("x.png")), 1) << out_;
  EXPECT_NE(out_.find("are the same file"), std::string::npos) << out_;
  EXPECT_EQ(run("merge " + recs + " --csv " + rec + " --md " + p("old.md")), 1) << out_;
  EXPECT_NE(out_.find("is one of the records read"), std::string::npos) << out_;
  EXPECT_EQ(run("merge " + recs + " --md " + p("old.md") + " --csv " + recs + "/one/../one/" +
                fs::path(rec).filename().string()), 1) << out_;
  EXPECT_EQ(run("merge " + recs + " --csv " + recs), 1) << out_;
  EXPECT_NE(out_.find("is the input folder"), std::string::npos) << out_;
  EXPECT_EQ(read(rec), rec_text);
  EXPECT_EQ(read(p("old.md")), "old md");
  EXPECT_FALSE(fs::exists(p("same")));

  // An output that cannot be written is found before any work, and the others are left as they were.
  EXPECT_EQ(run("merge " + recs + " --md " + p("old.md") + " --csv " + p("no/such/dir/a.csv")), 4) << out_;
  EXPECT_NE(out_.find(p("no/such/dir/a.csv")), std::string::npos) << out_;
  EXPECT_EQ(out_.find("run(s)"), std::string::npos) << "read records first: " << out_;
  EXPECT_EQ(read(p("old.md")), "old md");
  fs::create_directories(p("adir"));
  EXPECT_EQ(run("merge " + recs + " --md " + p("old.md") + " --csv " + p("adir")), 4) << out_;
  EXPECT_EQ(read(p("old.md")), "old md");

  // gnuplot missing: the plot fails, and no output changes or is left half-written.
  std::ofstream(p("old.csv")) << "old csv";
  std::ofstream(p("old.png")) << "old png";
  const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", "/nonexistent", 1);
  const int rc = run("merge " + recs + " --csv " + p("old.csv") + " --md " + p("old.md") + " --plot " + p("old.png"));
  ::setenv("PATH", path.c_str(), 1);
  EXPECT_EQ(rc, 4) << out_;
  EXPECT_NE(out_.find("gnuplot"), std::string::npos) << out_;
  EXPECT_EQ(read(p("old.csv")), "old csv");
  EXPECT_EQ(read(p("old.md")), "old md");
  EXPECT_EQ(read(p("old.png")), "old png");
  EXPECT_FALSE(fs::exists(p("old.png.dat")));
  EXPECT_FALSE(fs::exists(p("old.png.gp")));
  EXPECT_TRUE(named(".part").empty()) << named(".part").front();
  EXPECT_TRUE(named(".tmp").empty()) << named(".tmp").front();

  // And the same run with gnuplot writes all of them.
  if (!have_gnuplot()) GTEST_SKIP() << "SKIPPED LOUDLY: gnuplot is not installed, the plot is not checked";
  ASSERT_EQ(run("merge " + recs + " --csv " + p("old.csv") + " --md " + p("old.md") + " --plot " + p("old.png")), 0)
      << out_;
  EXPECT_NE(read(p("old.csv")).find("model,init,solver"), std::string::npos);
  EXPECT_NE(read(p("old.md")).find("## Runs"), std::string::npos);
  EXPECT_EQ(read(p("old.png")).substr(1, 3), "PNG");
  EXPECT_TRUE(fs::exists(p("old.png.dat")));
  EXPECT_TRUE(fs::exists(p("old.png.gp")));
  EXPECT_TRUE(named(".part").empty());
}

TEST_F(Runner, MergePlotRunsNoShellAndQuotesGnuplotStrings) {
  if (!have_gnuplot()) GTEST_SKIP() << "SKIPPED LOUDLY: gnuplot is not installed, the plot is not checked";
  const std::string recs = make_records("one", kOne);
  InDirectory here(dir_);  // relative names, as a shell command would take them
  const std::string png = "x'; touch INJECTED; echo '.png";
  ASSERT_EQ(run("merge " + recs + " --plot \"" + png + "\" --title \"Bob's run\""), 0) << out_;
  EXPECT_FALSE(fs::exists(p("INJECTED"))) << "the --plot path ran as a shell command";
  ASSERT_TRUE(fs::exists(p(png))) << out_;
  EXPECT_EQ(read(p(png)).substr(1, 3), "PNG");
  const std::string gp = read(p(png + ".gp"));
  EXPECT_NE(gp.find("set title 'Bob''s run'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("sm_output = 'x''; touch INJECTED; echo ''.png'"), std::string::npos) << gp;
  EXPECT_TRUE(named(".part").empty());
  // The script draws again on its own, to its own names.
  fs::remove(p(png));
  const std::string cmd = "gnuplot \"" + png + ".gp\" > /dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_TRUE(fs::exists(p(png)));
  EXPECT_FALSE(fs::exists(p("INJECTED")));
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
