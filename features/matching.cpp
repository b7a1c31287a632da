#include "matching.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "init_maps.hpp"

namespace sm::features {
namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Region descriptors in the normalised frame.
struct Nodes {
  Points c;                 // centroids, (x - centre) / scale
  Eigen::VectorXd area;     // fractions of the total area
  Eigen::VectorXd degree;   // reduced-graph degree + 1
};

Nodes nodes_of(const ModelFeatures& f) {
  const int R = static_cast<int>(f.regions.regions.size());
  Nodes n;
  n.c.resize(R, 3);
  n.area.resize(R);
  n.degree.resize(R);
  double total = 0;
  for (const Region& r : f.regions.regions) total += r.area;
  for (int i = 0; i < R; ++i) {
    const Region& r = f.regions.regions[i];
    n.c.row(i) = ((r.centroid - f.centre) / f.scale).transpose();
    n.area[i] = r.area / total;
    n.degree[i] = f.graph.degree[i] + 1.0;
  }
  return n;
}

double ratio(double x, double y) { return std::max(x, y) / std::min(x, y); }

Eigen::MatrixXd eq11(const Nodes& a, const Nodes& b, const Eigen::Matrix3d& R) {
  Eigen::MatrixXd s(a.c.rows(), b.c.rows());
  for (int i = 0; i < a.c.rows(); ++i) {
    const Eigen::Vector3d ci = R * a.c.row(i).transpose();
    for (int j = 0; j < b.c.rows(); ++j)
      s(i, j) = (ci - b.c.row(j).transpose()).norm() * ratio(a.area[i], b.area[j]) * ratio(a.degree[i], b.degree[j]);
  }
  return s;
}

double assignment_cost(const Eigen::MatrixXd& s, const std::vector<int>& asg) {
  double c = 0;
  for (int i = 0; i < static_cast<int>(asg.size()); ++i)
    if (asg[i] >= 0) c += s(i, asg[i]);
  return c;
}

// Principal axes of the surface (area-weighted face centroids about the centre), columns by
// ascending variance.
Eigen::Matrix3d principal_axes(const TriMesh& mesh, const Eigen::Vector3d& centre) {
  const Eigen::VectorXd areas = face_areas(mesh.V, mesh.F);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d c =
        (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))).transpose() / 3.0 - centre;
    C += areas[f] * c * c.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  return es.eigenvectors();
}

int top_degree_node(const Nodes& n) {
  int best = 0;
  for (int i = 1; i < n.c.rows(); ++i)
    if (n.degree[i] > n.degree[best] || (n.degree[i] == n.degree[best] && n.area[i] > n.area[best])) best = i;
  return best;
}
}  // namespace

std::vector<int> optimal_assignment(const Eigen::MatrixXd& cost) {
  const int rows = static_cast<int>(cost.rows()), cols = static_cast<int>(cost.cols());
  if (rows == 0 || cols == 0) return std::vector<int>(rows, -1);
  if (rows > cols) {  // assign the columns to rows instead
    const std::vector<int> t = optimal_assignment(cost.transpose());
    std::vector<int> out(rows, -1);
    for (int j = 0; j < cols; ++j) out[t[j]] = j;
    return out;
  }
  // Hungarian method with potentials (rows <= cols), 1-based with a virtual column 0.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(rows + 1, 0), v(cols + 1, 0);
  std::vector<int> p(cols + 1, 0), way(cols + 1, 0);
  for (int i = 1; i <= rows; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(cols + 1, inf);
    std::vector<char> used(cols + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= cols; ++j) {
        if (used[j]) continue;
        const double cur = cost(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) minv[j] = cur, way[j] = j0;
        if (minv[j] < delta) delta = minv[j], j1 = j;
      }
      for (int j = 0; j <= cols; ++j) {
        if (used[j]) u[p[j]] += delta, v[j] -= delta;
        else minv[j] -= delta;
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0);
  }
  std::vector<int> out(rows, -1);
  for (int j = 1; j <= cols; ++j)
    if (p[j] > 0) out[p[j] - 1] = j - 1;
  return out;
}

ModelFeatures analyse_features(const TriMesh& mesh, const FeatureOptions& options) {
  const auto t0 = Clock::now();
  ModelFeatures f;
  f.concavity = concavity_intensity(mesh);
  f.regions = feature_regions(mesh, f.concavity, options.regions);
  f.graph = region_graph(mesh, f.regions, options.graph);
  f.centre = surface_centroid(mesh);
  f.scale = f.concavity.scale;
  f.time_s = since(t0);
  return f;
}

FeatureMatch match_features(const TriMesh& a, const ModelFeatures& fa, const TriMesh& b, const ModelFeatures& fb,
                            const MatchOptions& opt) {
  const auto t0 = Clock::now();
  FeatureMatch out;
  const Nodes na = nodes_of(fa), nb = nodes_of(fb);
  if (na.c.rows() == 0 || nb.c.rows() == 0) return out;

  struct Candidate {
    Eigen::Matrix3d R;
    std::string name;
  };
  std::vector<Candidate> cands;
  {
    const int ta = top_degree_node(na), tb = top_degree_node(nb);
    const Eigen::Vector3d ua = na.c.row(ta).transpose(), ub = nb.c.row(tb).transpose();
    if (ua.norm() > 1e-9 && ub.norm() > 1e-9) {
      const Eigen::Matrix3d R0 = Eigen::Quaterniond::FromTwoVectors(ua, ub).toRotationMatrix();
      for (int k = 0; k < opt.spins; ++k) {
        const Eigen::Matrix3d spin = Eigen::AngleAxisd(2 * M_PI * k / opt.spins, ub.normalized()).toRotationMatrix();
        cands.push_back({spin * R0, "degree spin " + std::to_string(k)});
      }
    }
  }
  if (opt.principal_axes || cands.empty()) {
    const Eigen::Matrix3d Ea = principal_axes(a, fa.centre), Eb = principal_axes(b, fb.centre);
    for (int s = 0; s < 8; ++s) {
      Eigen::Vector3d d(s & 1 ? -1 : 1, s & 2 ? -1 : 1, s & 4 ? -1 : 1);
      const Eigen::Matrix3d R = Eb * d.asDiagonal() * Ea.transpose();
      if (R.determinant() < 0) continue;
      cands.push_back({R, std::string("axes ") + (d[0] > 0 ? '+' : '-') + (d[1] > 0 ? '+' : '-') + (d[2] > 0 ? '+' : '-')});
    }
  }
  // The frames as given: meshes of one kind usually come in a common frame (up and forward). A
  // rotation found above must beat it by the margin to be taken.
  cands.push_back({Eigen::Matrix3d::Identity(), "given frames"});
  out.candidates = static_cast<int>(cands.size());

  double best = std::numeric_limits<double>::infinity();
  std::vector<int> best_asg;
  for (const Candidate& cand : cands) {
    Eigen::Matrix3d R = cand.R;
    Eigen::MatrixXd s = eq11(na, nb, R);
    std::vector<int> asg = optimal_assignment(s);
    double cost = assignment_cost(s, asg);
    for (int it = 0; it < opt.refine_iterations; ++it) {
      Points X(0, 3), T(0, 3);
      Eigen::VectorXd w(0);
      for (int i = 0; i < static_cast<int>(asg.size()); ++i) {
        if (asg[i] < 0) continue;
        X.conservativeResize(X.rows() + 1, 3), T.conservativeResize(T.rows() + 1, 3);
        w.conservativeResize(w.size() + 1);
        X.row(X.rows() - 1) = na.c.row(i), T.row(T.rows() - 1) = nb.c.row(asg[i]);
        w[w.size() - 1] = std::min(na.area[i], nb.area[asg[i]]);
      }
      if (X.rows() < 2) break;
      const Eigen::Matrix3d R2 = best_rotation(X, T, w);
      const Eigen::MatrixXd s2 = eq11(na, nb, R2);
      const std::vector<int> asg2 = optimal_assignment(s2);
      const double c2 = assignment_cost(s2, asg2);
      if (!(c2 < cost - 1e-12)) break;
      R = R2, s = s2, asg = asg2, cost = c2;
    }
    const double ranked = cand.name == "given frames" ? cost * opt.given_frame_margin : cost;
    if (ranked < best - 1e-12) {
      best = ranked, out.cost = cost, best_asg = asg, out.rotation = R, out.alignment = cand.name;
    }
  }
  const Eigen::MatrixXd s = eq11(na, nb, out.rotation);
  for (int i = 0; i < static_cast<int>(best_asg.size()); ++i)
    if (best_asg[i] >= 0 && s(i, best_asg[i]) <= opt.max_region_cost) out.regions.push_back({i, best_asg[i], s(i, best_asg[i])});

  // Feature points inside every matched pair, after moving the regions' centroids together.
  auto normalised = [](const TriMesh& m, const ModelFeatures& f, int v) {
    return Eigen::Vector3d((m.V.row(v).transpose() - f.centre) / f.scale);
  };
  for (const RegionPair& rp : out.regions) {
    std::vector<int> pa, pb;
    for (int v : fa.regions.feature_points)
      if (fa.regions.vertex_region[v] == rp.a) pa.push_back(v);
    for (int v : fb.regions.feature_points)
      if (fb.regions.vertex_region[v] == rp.b) pb.push_back(v);
    if (pa.empty() || pb.empty()) continue;
    const Eigen::Vector3d ca = na.c.row(rp.a).transpose(), cb = nb.c.row(rp.b).transpose();
    Eigen::MatrixXd d(pa.size(), pb.size());
    for (size_t i = 0; i < pa.size(); ++i) {
      const Eigen::Vector3d p = out.rotation * (normalised(a, fa, pa[i]) - ca) + cb;
      for (size_t j = 0; j < pb.size(); ++j) d(i, j) = (p - normalised(b, fb, pb[j])).norm();
    }
    const std::vector<int> asg = optimal_assignment(d);
    for (size_t i = 0; i < pa.size(); ++i)
      if (asg[i] >= 0 && d(i, asg[i]) <= opt.max_point_distance)
        out.points.push_back({pa[i], pb[asg[i]], rp.a, rp.b, d(i, asg[i])});
  }
  out.time_s = since(t0);
  return out;
}

}  // namespace sm::features
