// sm_correspondence run as a user would: ground-truth pairs reproduce the motion they were built
// with, the error of a perfect map is 0 and that of a map moved by a known offset is that offset,
// quality counts a known flip and a known intersection, and malformed inputs are refused (exit 2,
// the file and line named, no output written).
#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>

#include <nlohmann/json.hpp>

#include "mesh_io.hpp"
#include "program_test.hpp"
#include "shapes.hpp"
#include "topology.hpp"

namespace {

using nlohmann::json;
using Eigen::Vector3d;

struct Row {
  int face = -1;
  double u = 0, v = 0, w = 0;
};

std::vector<Row> read_truth(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "vertex,face,u,v,w");
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    int i = 0;
    Row r;
    ss >> i >> r.face >> r.u >> r.v >> r.w;
    EXPECT_EQ(i, static_cast<int>(rows.size()));
    rows.push_back(r);
  }
  return rows;
}

Vector3d at(const sm::TriMesh& m, const Row& r) {
  return r.u * m.V.row(m.F(r.face, 0)).transpose() + r.v * m.V.row(m.F(r.face, 1)).transpose() +
         r.w * m.V.row(m.F(r.face, 2)).transpose();
}

Vector3d vec(const json& j) { return Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); }

/// Where make-truth says it sends p: the waves, then the rigid motion (from its --json record).
Vector3d expected_position(const json& info, Vector3d p) {
  for (const auto& w : info["deformation"]["waves"])
    p += w["amplitude"].get<double>() * std::sin(w["omega"].get<double>() * vec(w["k"]).dot(p) + w["phase"].get<double>()) *
         vec(w["d"]);
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = info["rigid"]["R"][r][c].get<double>();
  const Vector3d centre = vec(info["rigid"]["centre"]);
  return R * (p - centre) + centre + vec(info["rigid"]["translation"]);
}

double area(const sm::TriMesh& m) { return sm::face_areas(m.V, m.F).sum(); }

void write_obj(const std::string& path, const sm::Points& V, const sm::Faces& F) {
  std::ofstream out(path);
  out.precision(17);
  for (int i = 0; i < V.rows(); ++i) out << "v " << V(i, 0) << " " << V(i, 1) << " " << V(i, 2) << "\n";
  for (int f = 0; f < F.rows(); ++f) out << "f " << F(f, 0) + 1 << " " << F(f, 1) + 1 << " " << F(f, 2) + 1 << "\n";
}

json read_json(const std::string& path) {
  std::ifstream in(path);
  return json::parse(in);
}

class Correspondence : public sm::testing::ProgramTest {
 protected:
  Correspondence() : ProgramTest(SM_CORRESPONDENCE, "sm_correspondence_test_") {}
  void SetUp() override {
    ProgramTest::SetUp();
    A_ = sm::shapes::bumpy_sphere(2, 0.3, 7u);  // 162 V
    sm::write_mesh(p("a.obj"), A_);
  }
  /// make-truth with remesh none into b.obj / t.csv / i.json.
  void make_pair() {
    ASSERT_EQ(run("make-truth " + p("a.obj") + " -o " + p("b.obj") + " --truth " + p("t.csv") + " --json " + p("i.json") +
                  " --seed 3 --rotate 40 --deform 0.05"),
              0)
        << out_;
    B_ = sm::read_mesh(p("b.obj"));
    truth_ = read_truth(p("t.csv"));
  }
  sm::TriMesh A_, B_;
  std::vector<Row> truth_;
};

TEST_F(Correspondence, MakeTruthWithoutRemeshingIsExact) {
  make_pair();
  const json info = read_json(p("i.json"));
  const auto topo = sm::analyse_topology(B_);
  EXPECT_TRUE(topo.accepted && topo.outward) << out_;
  EXPECT_EQ(topo.genus, 0);
  ASSERT_EQ(B_.num_vertices(), A_.num_vertices());
  ASSERT_EQ(static_cast<int>(truth_.size()), A_.num_vertices());
  const double tol = 1e-12 * std::sqrt(area(B_));
  int same_index = 0;
  for (int i = 0; i < A_.num_vertices(); ++i) {
    const Vector3d want = expected_position(info, A_.V.row(i).transpose());
    EXPECT_LT((at(B_, truth_[i]) - want).norm(), tol) << "vertex " << i;
    // a corner of the face, exactly
    EXPECT_EQ(std::max({truth_[i].u, truth_[i].v, truth_[i].w}), 1.0);
    if ((B_.V.row(i).transpose() - want).norm() < tol) ++same_index;
  }
  EXPECT_LT(same_index, A_.num_vertices() / 2) << "B's vertex order is (nearly) A's";
  // the motion is not trivial: the deformation moves points relative to the rigid motion
  EXPECT_GT(info["deformation"]["waves"][0]["amplitude"].get<double>(), 0);
}

TEST_F(Correspondence, MakeTruthSubdivisionAndDecimationGiveValidMeshesAndTruth) {
  ASSERT_EQ(run("make-truth " + p("a.obj") + " -o " + p("s.off") + " --truth " + p("ts.csv") + " --json " + p("is.json") +
                " --remesh subdivide --seed 5"),
            0)
      << out_;
  const sm::TriMesh S = sm::read_mesh(p("s.off"));
  const auto ts = sm::analyse_topology(S);
  EXPECT_TRUE(ts.accepted && ts.outward && ts.genus == 0);
  EXPECT_EQ(S.num_vertices(), A_.num_vertices() + 3 * A_.num_faces() / 2);
  const auto rs = read_truth(p("ts.csv"));
  ASSERT_EQ(static_cast<int>(rs.size()), A_.num_vertices());
  const json is = read_json(p("is.json"));
  for (int i = 0; i < A_.num_vertices(); ++i)
    EXPECT_LT((at(S, rs[i]) - expected_position(is, A_.V.row(i).transpose())).norm(), 1e-12 * std::sqrt(area(S)));

  const sm::TriMesh fine = sm::shapes::bumpy_sphere(3, 0.3, 7u);  // 642 V
  sm::write_mesh(p("fine.obj"), fine);
  ASSERT_EQ(run("make-truth " + p("fine.obj") + " -o " + p("d.obj") + " --truth " + p("td.csv") + " --json " +
                p("id.json") + " --remesh decimate:150"),
            0)
      << out_;
  const sm::TriMesh D = sm::read_mesh(p("d.obj"));
  const auto td = sm::analyse_topology(D);
  EXPECT_TRUE(td.accepted && td.outward && td.genus == 0);
  EXPECT_NEAR(D.num_vertices(), 150, 5);
  const auto rd = read_truth(p("td.csv"));
  ASSERT_EQ(static_cast<int>(rd.size()), fine.num_vertices());
  const json id = read_json(p("id.json"));
  // the truth is the closest point on the decimated surface: near the moved vertex
  const double s = std::sqrt(area(D));
  const double max_closest = id["truth_info"]["closest_distance_max_over_sqrt_area"].get<double>();
  EXPECT_LT(max_closest, 0.05);
  for (int i = 0; i < fine.num_vertices(); ++i)
    EXPECT_LE((at(D, rd[i]) - expected_position(id, fine.V.row(i).transpose())).norm(), max_closest * s * (1 + 1e-9) + 1e-12);
}

TEST_F(Correspondence, ErrorOfAPerfectAndOfAnOffsetMap) {
  make_pair();
  const int nA = A_.num_vertices(), nB = B_.num_vertices();
  const double s = std::sqrt(area(B_));
  // --map with the truth itself
  ASSERT_EQ(run("error " + p("a.obj") + " " + p("b.obj") + " --truth " + p("t.csv") + " --map " + p("t.csv") + " --json " +
                p("e0.json")),
            0)
      << out_;
  EXPECT_EQ(read_json(p("e0.json"))["error"]["max"].get<double>(), 0.0);

  // a morph directory whose merged_b.obj holds the truth positions, B's vertices and a few extra ones
  std::filesystem::create_directories(p("m"));
  const Vector3d offset = Vector3d(3, -2, 6).normalized() * 0.01 * s;
  sm::Points V(nA + nB + 3, 3);
  for (int i = 0; i < nA; ++i) V.row(i) = at(B_, truth_[i]).transpose();
  V.middleRows(nA, nB) = B_.V;
  V.bottomRows(3) << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  sm::Faces F = B_.F.array() + nA;
  write_obj(p("m/merged_b.obj"), V, F);
  // landmarks: A's vertex i and the B vertex it is (the truth's corner), with comments
  {
    std::ofstream lm(p("lm.txt"));
    lm << "# A B\n\n";
    for (int i = 0; i < nA; i += 20) {
      const Row& r = truth_[i];
      lm << i << " " << B_.F(r.face, r.u == 1 ? 0 : r.v == 1 ? 1 : 2) << "   # landmark\n";
    }
  }
  ASSERT_EQ(run("error " + p("a.obj") + " " + p("b.obj") + " --truth " + p("t.csv") + " --morph " + p("m") +
                " --landmarks " + p("lm.txt") + " --json " + p("e1.json")),
            0)
      << out_;
  json e1 = read_json(p("e1.json"));
  EXPECT_LT(e1["error"]["max"].get<double>(), 1e-12);
  EXPECT_LT(e1["landmarks"]["max"].get<double>(), 1e-12);
  EXPECT_EQ(e1["landmarks"]["count"].get<int>(), (nA + 19) / 20);
  EXPECT_NE(out_.find("mean 0"), std::string::npos) << out_;

  for (int i = 0; i < nA; ++i) V.row(i) += offset.transpose();
  write_obj(p("m/merged_b.obj"), V, F);
  ASSERT_EQ(run("error " + p("a.obj") + " " + p("b.obj") + " --truth " + p("t.csv") + " --morph " + p("m") +
                " --landmarks " + p("lm.txt") + " --json " + p("e2.json")),
            0)
      << out_;
  const json e2 = read_json(p("e2.json"));
  for (const char* k : {"mean", "median", "p90", "max"}) {
    EXPECT_NEAR(e2["error"][k].get<double>(), 0.01, 1e-9) << k;
    EXPECT_NEAR(e2["landmarks"][k].get<double>(), 0.01, 1e-9) << k;
  }
}

TEST_F(Correspondence, QualityOfIdenticalEndsAndOfAKnownFlipAndIntersection) {
  const sm::TriMesh ico = sm::shapes::icosphere(2);
  std::filesystem::create_directories(p("same"));
  sm::write_mesh(p("same/merged_a.obj"), ico);
  sm::write_mesh(p("same/merged_b.obj"), ico);
  ASSERT_EQ(run("quality --morph " + p("same") + " --json " + p("q0.json")), 0) << out_;
  const json q0 = read_json(p("q0.json"));
  ASSERT_EQ(q0["per_t"].size(), 3u);
  for (const auto& r : q0["per_t"]) {
    EXPECT_EQ(r["flipped_faces"].get<int>(), 0);
    EXPECT_EQ(r["self_intersections"]["intersecting_pairs"].get<int>(), 0);
    EXPECT_NEAR(r["area_ratio"].get<double>(), 1.0, 1e-12);
    EXPECT_NEAR(r["face_area_ratio"]["min"].get<double>(), 1.0, 1e-12);
    EXPECT_NEAR(r["face_area_ratio"]["max"].get<double>(), 1.0, 1e-12);
  }

  // three triangles: face 0 turns over half-way (its normal +z at both ends, -z at t = 0.5); face 2
  // passes down through the fixed face 1 (they cross at t = 0.5 only)
  sm::Points Va(9, 3), Vb(9, 3);
  Va << 0, 0, 0, 1, 0, 0, 0, 1, 0, 10, 0, 10, 12, 0, 10, 10, 2, 10, 10.5, 0.5, 11, 11, 0.5, 11, 10.75, 0.5, 12;
  Vb << 0, 0, 0, -1, 0.1, 0, 0.2, -1, 0, 10, 0, 10, 12, 0, 10, 10, 2, 10, 10.5, 0.5, 8, 11, 0.5, 8, 10.75, 0.5, 9;
  sm::Faces F(3, 3);
  F << 0, 1, 2, 3, 4, 5, 6, 7, 8;
  std::filesystem::create_directories(p("hand"));
  write_obj(p("hand/merged_a.obj"), Va, F);
  write_obj(p("hand/merged_b.obj"), Vb, F);
  ASSERT_EQ(run("quality --morph " + p("hand") + " --t 0.25,0.5,0.75 --json " + p("q1.json")), 0) << out_;
  const json q1 = read_json(p("q1.json"));
  const int flips[3] = {0, 1, 0}, pairs[3] = {0, 1, 0};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(q1["per_t"][k]["flipped_faces"].get<int>(), flips[k]) << k;
    EXPECT_EQ(q1["per_t"][k]["self_intersections"]["intersecting_pairs"].get<int>(), pairs[k]) << k;
  }
  EXPECT_EQ(q1["ends"]["t0"]["self_intersections"]["intersecting_pairs"].get<int>(), 0);
  EXPECT_EQ(q1["ends"]["t1"]["self_intersections"]["intersecting_pairs"].get<int>(), 0);
}

TEST_F(Correspondence, MalformedInputsAreRefusedWithTheFileAndLine) {
  make_pair();
  const std::string err = "error " + p("a.obj") + " " + p("b.obj") + " ";
  const std::string json_out = " --json " + p("out.json");
  // a bad number on line 3 of the truth
  {
    std::ifstream in(p("t.csv"));
    std::string text((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(p("bad.csv")) << text.substr(0, text.find('\n', text.find('\n') + 1) + 1) << "1,2,abc,0,0\n";
  }
  EXPECT_EQ(run(err + "--truth " + p("bad.csv") + " --map " + p("t.csv") + json_out), 2) << out_;
  EXPECT_NE(out_.find("bad.csv:3"), std::string::npos) << out_;
  EXPECT_FALSE(std::filesystem::exists(p("out.json")));
  // a truth with too few rows (the header and one row)
  {
    std::ifstream in(p("t.csv"));
    std::string h, r1;
    std::getline(in, h);
    std::getline(in, r1);
    std::ofstream(p("short.csv")) << h << "\n" << r1 << "\n";
  }
  EXPECT_EQ(run(err + "--truth " + p("short.csv") + " --map " + p("t.csv") + json_out), 2) << out_;
  EXPECT_NE(out_.find("short.csv"), std::string::npos) << out_;
  // a missing truth, a missing morph
  EXPECT_EQ(run(err + "--truth " + p("none.csv") + " --map " + p("t.csv") + json_out), 2) << out_;
  EXPECT_NE(out_.find("none.csv"), std::string::npos) << out_;
  EXPECT_EQ(run(err + "--truth " + p("t.csv") + " --morph " + p("nodir") + json_out), 2) << out_;
  EXPECT_NE(out_.find("merged_b.obj"), std::string::npos) << out_;
  // a merged mesh with too few vertices
  std::filesystem::create_directories(p("m"));
  write_obj(p("m/merged_b.obj"), B_.V, B_.F);
  EXPECT_EQ(run(err + "--truth " + p("t.csv") + " --morph " + p("m") + json_out), 2) << out_;
  EXPECT_NE(out_.find("merged_b.obj"), std::string::npos) << out_;
  // a bad landmark line
  std::ofstream(p("lm.txt")) << "# ok\n0 1\n5 x\n";
  EXPECT_EQ(run(err + "--truth " + p("t.csv") + " --map " + p("t.csv") + " --landmarks " + p("lm.txt") + json_out), 2)
      << out_;
  EXPECT_NE(out_.find("lm.txt:3"), std::string::npos) << out_;
  EXPECT_FALSE(std::filesystem::exists(p("out.json")));
  // quality: ends with different faces
  std::filesystem::create_directories(p("q"));
  sm::write_mesh(p("q/merged_a.obj"), sm::shapes::icosphere(1));
  sm::TriMesh other = sm::shapes::icosphere(1);
  other.F.row(0) = other.F.row(0).reverse().eval();
  write_obj(p("q/merged_b.obj"), other.V, other.F);
  EXPECT_EQ(run("quality --morph " + p("q") + json_out), 2) << out_;
  EXPECT_NE(out_.find("merged_b.obj"), std::string::npos) << out_;
  EXPECT_FALSE(std::filesystem::exists(p("out.json")));
  // usage errors: exit 1
  EXPECT_EQ(run(err + "--truth " + p("t.csv") + json_out), 1) << out_;  // neither --morph nor --map
  EXPECT_EQ(run("make-truth " + p("a.obj") + " -o " + p("x.obj") + " --truth " + p("x.csv") + " --remesh foo"), 1) << out_;
  EXPECT_EQ(run("make-truth " + p("a.obj") + " -o " + p("a.obj") + " --truth " + p("x.csv")), 1) << out_;
  EXPECT_EQ(run("quality --morph " + p("q") + " --t 0.5,2"), 1) << out_;
  EXPECT_EQ(run("bogus"), 1) << out_;
  EXPECT_FALSE(std::filesystem::exists(p("x.obj")));
  EXPECT_FALSE(std::filesystem::exists(p("x.csv")));
}

}  // namespace
