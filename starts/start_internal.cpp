// Helpers shared by the initial maps of starts/: see start_internal.hpp.
#include "start_internal.hpp"

#include <Eigen/SparseCholesky>

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "problem.hpp"  // det3
#include "timing.hpp"

namespace sm::start_internal {

std::string fmt(double v, int prec) {
  std::ostringstream s;
  s.precision(prec);
  s << v;
  return s.str();
}

void check_inputs(const TriMesh& mesh, const Points& target, const char* who) {
  const Eigen::Index n = mesh.V.rows();
  if (target.rows() != n)
    throw std::invalid_argument(std::string(who) + ": target has " + std::to_string(target.rows()) +
                                " rows but the mesh has " + std::to_string(n) + " vertices");
  if (mesh.F.rows() == 0) throw std::invalid_argument(std::string(who) + ": the mesh has no faces");
  if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= n)
    throw std::invalid_argument(std::string(who) + ": a face index is outside [0, #V)");
}

double cover_of(const Faces& F, const Points& X) {
  const double* x = X.data();
  double sum = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const double* a = x + 3 * F(f, 0);
    const double* b = x + 3 * F(f, 1);
    const double* c = x + 3 * F(f, 2);
    const double den = 1.0 + (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) + (b[0] * c[0] + b[1] * c[1] + b[2] * c[2]) +
                       (c[0] * a[0] + c[1] * a[1] + c[2] * a[2]);
    sum += 2.0 * std::atan2(det3(a, b, c), den);
  }
  return sum / (4.0 * kPi);
}

FastCheck fast_check(const Faces& F, const Points& X) {
  FastCheck r;
  if (!X.allFinite()) {
    r.finite = false;
    r.folds = static_cast<int>(F.rows());
    return r;
  }
  const double* x = X.data();
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const double d = det3(x + 3 * F(f, 0), x + 3 * F(f, 1), x + 3 * F(f, 2));
    if (!(d > 0)) ++r.folds;
    r.min_det = std::min(r.min_det, d);
  }
  if (r.folds == 0) r.cover = cover_of(F, X);
  return r;
}

Eigen::SparseMatrix<double> dirichlet_laplacian(const Conn& C, const std::vector<int>& index, int count,
                                                const std::vector<char>* ignore) {
  Eigen::SparseMatrix<double> A(count, count);
  if (count == 0) return A;
  Eigen::VectorXi sizes = Eigen::VectorXi::Ones(count);
  for (int v = 0; v < C.n; ++v)
    if (index[v] >= 0)
      for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k) sizes[index[v]] += index[C.nbr[k]] >= 0;
  A.reserve(sizes);
  for (int v = 0; v < C.n; ++v) {
    const int i = index[v];
    if (i < 0) continue;
    int deg = 0;
    for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k) {
      const int w = C.nbr[k];
      if (ignore && (*ignore)[w]) continue;
      ++deg;
      if (index[w] >= 0) A.insert(index[w], i) = -1.0;
    }
    A.insert(i, i) = deg;
  }
  A.makeCompressed();
  return A;
}

bool solve_spd(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& X) {
  if (A.rows() == 0) {
    X.resize(0, B.cols());
    return true;
  }
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  if (ldlt.info() != Eigen::Success) return false;
  X = ldlt.solve(B);
  return ldlt.info() == Eigen::Success && X.allFinite();
}

Eigen::VectorXd vertex_areas(const TriMesh& mesh) {
  const Eigen::VectorXd fa = face_areas(mesh.V, mesh.F);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(mesh.V.rows());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) a[mesh.F(f, k)] += fa[f] / 3.0;
  const double total = a.sum();
  if (!(total > 0) || !std::isfinite(total)) a.setOnes();  // degenerate geometry: uniform weights
  return a;
}

void finish_rotated(InitResult& res, const Faces& F, Points X, const Points& target) {
  Points rotated = X;
  rotate_onto(rotated, target);
  Certificate c = certify_sphere_map(F, rotated);
  if (!c.valid) {
    Certificate c0 = certify_sphere_map(F, X);
    if (c0.valid) {
      res.X = std::move(X);
      res.certificate = c0;
      res.message += "; rotating onto the target made it invalid, kept unrotated";
      return;
    }
  }
  res.X = std::move(rotated);
  res.certificate = c;
}

void describe_invalid(InitResult& res) {
  const Certificate& c = res.certificate;
  std::ostringstream s;
  s << "; certificate: INVALID (flipped " << c.flipped_faces << ", degenerate " << c.degenerate_faces << ", cover "
    << c.cover << ", min det " << c.min_det << ")";
  res.message += s.str();
}

InitResult failed_result(const TriMesh& mesh, InitMethod m, const std::string& why, Clock::time_point t0) {
  InitResult res;
  res.method = m;
  res.X = central_projection(mesh, surface_centroid(mesh));
  res.certificate = certify_sphere_map(mesh.F, res.X);
  res.success = false;
  res.message = why;
  res.time_s = seconds_since(t0);
  return res;
}

std::vector<double> arc_fractions(const Points& V, const std::vector<int>& chain, int s0) {
  const int d = static_cast<int>(chain.size());
  std::vector<double> cum(d + 1, 0.0), frac(d);
  bool strictly = true;
  for (int k = 0; k < d; ++k) {
    const double l = (row(V, chain[(s0 + k + 1) % d]) - row(V, chain[(s0 + k) % d])).norm();
    strictly = strictly && l > 0 && std::isfinite(l);
    cum[k + 1] = cum[k] + (std::isfinite(l) ? l : 0.0);
  }
  for (int k = 0; k < d; ++k) frac[k] = strictly ? cum[k] / cum[d] : double(k) / d;
  return frac;
}

}  // namespace sm::start_internal
