#include "guided.hpp"

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include "errors.hpp"
#include "init_maps.hpp"

namespace sm::features {
namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

void residuals(const Points& sb, const Points& sa, const std::vector<Landmark>& pairs, double& mean, double& max) {
  mean = max = 0;
  for (const Landmark& p : pairs) {
    const double r = angle(sb.row(p.b).transpose(), sa.row(p.a).transpose());
    mean += r;
    max = std::max(max, r);
  }
  mean /= static_cast<double>(pairs.size());
}

double rotation_angle(const Eigen::Matrix3d& R) { return std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0)); }

// Biharmonic extension over the mesh's vertex graph of displacements given at the pair vertices:
// with L the uniform graph Laplacian and Q = L^T L, Q_uu d_u = -Q_uk d_k (three right-hand sides).
// Biharmonic rather than harmonic: on a surface, harmonic interpolation of point values is a
// spike at each point (the displacement falls off like a logarithm, so a pair would drag only its
// own neighbourhood and squeeze it); the biharmonic field is smooth and spreads the displacement.
Points smooth_field(const Faces& F, int n, const std::vector<int>& fixed, const Points& fixed_values) {
  const VertexFaces nb = vertex_neighbours(F, n);
  std::vector<Eigen::Triplet<double>> trip;
  for (int v = 0; v < n; ++v) {
    trip.emplace_back(v, v, nb.ptr[v + 1] - nb.ptr[v]);
    for (int k = nb.ptr[v]; k < nb.ptr[v + 1]; ++k) trip.emplace_back(v, nb.idx[k], -1.0);
  }
  Eigen::SparseMatrix<double> L(n, n);
  L.setFromTriplets(trip.begin(), trip.end());
  const Eigen::SparseMatrix<double> Q = L.transpose() * L;
  std::vector<int> slot(n, -1), fixed_row(n, -1);
  for (size_t k = 0; k < fixed.size(); ++k) fixed_row[fixed[k]] = static_cast<int>(k);
  int u = 0;
  for (int v = 0; v < n; ++v)
    if (fixed_row[v] < 0) slot[v] = u++;
  Points d = Points::Zero(n, 3);
  for (size_t k = 0; k < fixed.size(); ++k) d.row(fixed[k]) = fixed_values.row(k);
  if (u == 0) return d;
  std::vector<Eigen::Triplet<double>> tq;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(u, 3);
  for (int c = 0; c < Q.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(Q, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      if (slot[r] < 0) continue;
      if (slot[c] >= 0) tq.emplace_back(slot[r], slot[c], it.value());
      else rhs.row(slot[r]) -= it.value() * fixed_values.row(fixed_row[c]);
    }
  Eigen::SparseMatrix<double> Quu(u, u);
  Quu.setFromTriplets(tq.begin(), tq.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(Quu);
  if (solver.info() != Eigen::Success) return d;  // a component without pairs: no displacement
  const Eigen::MatrixXd x = solver.solve(rhs);
  for (int v = 0; v < n; ++v)
    if (slot[v] >= 0) d.row(v) = x.row(slot[v]);
  return d;
}
}  // namespace

const char* to_string(GuidedMode m) {
  switch (m) {
    case GuidedMode::Rotation: return "rotation";
    case GuidedMode::Paper: return "paper";
    case GuidedMode::Elastic: return "elastic";
  }
  return "?";
}

GuidedMode parse_guided_mode(const std::string& s) {
  if (s == "rotation") return GuidedMode::Rotation;
  if (s == "paper") return GuidedMode::Paper;
  if (s == "elastic") return GuidedMode::Elastic;
  throw std::invalid_argument("unknown feature-guided mode '" + s + "' (rotation, paper or elastic)");
}

std::vector<Landmark> read_landmarks(const std::string& path, int na, int nb, int min_pairs) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot be read");
  std::vector<Landmark> out;
  std::vector<int> line_of_a(na, 0), line_of_b(nb, 0);
  std::string line;
  int lineno = 0;
  auto fail = [&](const std::string& what) { throw InputError(path + ":" + std::to_string(lineno) + ": " + what); };
  auto parse_index = [&](const std::string& tok, int count, const char* mesh) {
    if (tok.empty() || tok.size() > 10 || !std::all_of(tok.begin(), tok.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; }))
      fail("'" + tok.substr(0, 40) + "' is not a vertex index (a non-negative integer)");
    const long v = std::stol(tok);
    if (v >= count)
      fail("vertex " + tok + " of " + mesh + " is out of range (it has " + std::to_string(count) + " vertices)");
    return static_cast<int>(v);
  };
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::vector<std::string> tok;
    for (std::string t; ss >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    if (tok.size() != 2) fail("expected two vertex indices 'vertex_of_A vertex_of_B', found " + std::to_string(tok.size()) + " fields");
    Landmark p{parse_index(tok[0], na, "A"), parse_index(tok[1], nb, "B")};
    if (line_of_a[p.a]) fail("vertex " + tok[0] + " of A is already paired on line " + std::to_string(line_of_a[p.a]));
    if (line_of_b[p.b]) fail("vertex " + tok[1] + " of B is already paired on line " + std::to_string(line_of_b[p.b]));
    line_of_a[p.a] = line_of_b[p.b] = lineno;
    out.push_back(p);
  }
  if (in.bad()) throw InputError(path + ": read error");
  if (static_cast<int>(out.size()) < min_pairs)
    throw InputError(path + ": has " + std::to_string(out.size()) + " landmark pairs, at least " +
                     std::to_string(min_pairs) + " needed");
  return out;
}

GuidedResult guide_sphere_map(const TriMesh& mesh_b, const Points& sphere_b, const Points& sphere_a,
                              const std::vector<Landmark>& all_pairs, const GuidedOptions& opt, int protected_pairs) {
  const auto t0 = Clock::now();
  const int n = mesh_b.num_vertices();
  if (all_pairs.empty()) throw std::invalid_argument("feature-guided map: no pairs");
  if (sphere_b.rows() != n) throw std::invalid_argument("feature-guided map: B's map does not match its mesh");
  for (const Landmark& p : all_pairs)
    if (p.a < 0 || p.a >= sphere_a.rows() || p.b < 0 || p.b >= n)
      throw std::invalid_argument("feature-guided map: a pair is out of range");
  GuidedResult r;

  // Closed form: the best rotation of B's pair points onto A's; then the pairs it leaves far
  // apart (mismatches: outliers against the median) are dropped and the rotation recomputed.
  auto rotation_of = [&](const std::vector<Landmark>& ps) {
    const int k = static_cast<int>(ps.size());
    Points from(k, 3), to(k, 3);
    for (int i = 0; i < k; ++i) from.row(i) = sphere_b.row(ps[i].b), to.row(i) = sphere_a.row(ps[i].a);
    return k >= 2 ? best_rotation(from, to)
                  : Eigen::Matrix3d(Eigen::Quaterniond::FromTwoVectors(from.row(0).transpose(), to.row(0).transpose())
                                        .toRotationMatrix());
  };
  std::vector<Landmark> pairs = all_pairs;
  std::vector<char> keep(all_pairs.size(), 1);
  r.rotation = rotation_of(pairs);
  while (opt.outlier_factor > 0 && pairs.size() > 3) {
    std::vector<double> ang(all_pairs.size());
    std::vector<double> kept_ang;
    for (size_t i = 0; i < all_pairs.size(); ++i) {
      ang[i] = angle(r.rotation * sphere_b.row(all_pairs[i].b).transpose(), sphere_a.row(all_pairs[i].a).transpose());
      if (keep[i]) kept_ang.push_back(ang[i]);
    }
    std::nth_element(kept_ang.begin(), kept_ang.begin() + kept_ang.size() / 2, kept_ang.end());
    const double limit = std::max(0.05, opt.outlier_factor * kept_ang[kept_ang.size() / 2]);
    bool dropped = false;
    for (size_t i = static_cast<size_t>(std::max(0, protected_pairs)); i < all_pairs.size(); ++i)
      if (keep[i] && ang[i] > limit) keep[i] = 0, dropped = true;
    if (!dropped) break;
    pairs.clear();
    for (size_t i = 0; i < all_pairs.size(); ++i)
      if (keep[i]) pairs.push_back(all_pairs[i]);
    if (pairs.size() < 2) break;
    r.rotation = rotation_of(pairs);
  }
  for (size_t i = 0; i < all_pairs.size(); ++i) (keep[i] ? r.used : r.outliers).push_back(all_pairs[i]);
  pairs = r.used;
  residuals(sphere_b, sphere_a, pairs, r.residual_before, r.residual_before_max);  // over the pairs kept
  const int k = static_cast<int>(pairs.size());
  const Points rotated = sphere_b * r.rotation.transpose();
  residuals(rotated, sphere_a, pairs, r.residual_rotated, r.residual_rotated_max);
  r.time_rotation_s = since(t0);

  if (opt.mode == GuidedMode::Rotation) {
    r.sphere = rotated;
  } else {
    const std::string name = !opt.backend.empty() ? opt.backend : opt.mode == GuidedMode::Paper ? "ipopt" : "newton";
    auto backend = create_backend(name);
    if (!backend) throw std::invalid_argument("unknown or not compiled-in solver '" + name + "'");
    Points target = Points::Zero(n, 3);
    Points start;
    if (opt.mode == GuidedMode::Paper) {
      // eq. 12 as eq. 8's linear form: f = sum_k (1 - S_A(a_k) . v_{b_k}) + const
      for (const Landmark& p : pairs) target.row(p.b) += sphere_a.row(p.a);
      start = sphere_b;
    } else {
      std::vector<int> fixed(k);
      Points disp(k, 3);
      for (int i = 0; i < k; ++i) fixed[i] = pairs[i].b, disp.row(i) = sphere_a.row(pairs[i].a) - rotated.row(pairs[i].b);
      const Points d = smooth_field(mesh_b.F, n, fixed, disp);
      for (int v = 0; v < n; ++v) {
        const Eigen::RowVector3d t = rotated.row(v) + d.row(v);
        target.row(v) = t.norm() > 1e-12 ? Eigen::RowVector3d(t.normalized()) : Eigen::RowVector3d(rotated.row(v));
      }
      for (const Landmark& p : pairs) target.row(p.b) = opt.landmark_weight * sphere_a.row(p.a);
      start = rotated;
    }
    SphereProblem problem(mesh_b.F, target, opt.eps_fraction,
                          opt.mode == GuidedMode::Paper ? ConstraintMode::Paper : ConstraintMode::PerFace);
    if (opt.mode == GuidedMode::Paper) {
      const auto edges = problem.edges();
      std::vector<double> values(edges.size()), bands(edges.size());
      for (size_t e = 0; e < edges.size(); ++e) {
        values[e] = sphere_b.row(edges[e][0]).dot(sphere_b.row(edges[e][1]));
        bands[e] = opt.edge_band * (1.0 - values[e]);
      }
      problem.set_edge_constraints(values, bands);
    }
    r.constraints = problem.num_constraints();
    r.solve = backend->solve(problem, start, opt.solver);
    r.solved = true;
    r.sphere = r.solve.X;
    if (opt.mode == GuidedMode::Paper && r.solve.end_state != EndState::Invalid) {
      const Eigen::Matrix3d Rs = best_rotation(sphere_b, r.sphere);
      r.rotation_disagreement = rotation_angle(Rs * r.rotation.transpose());
      r.rigidity_error = (r.sphere - sphere_b * Rs.transpose()).rowwise().norm().maxCoeff();
    }
    r.message = r.solve.message;
  }
  r.certificate = certify_sphere_map(mesh_b.F, r.sphere);
  r.valid = r.certificate.valid && (!r.solved || r.solve.end_state != EndState::Invalid);
  residuals(r.sphere, sphere_a, pairs, r.residual_after, r.residual_after_max);
  r.time_s = since(t0);
  return r;
}

}  // namespace sm::features
