#include "problem.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace sm {

const char* to_string(ConstraintMode m) { return m == ConstraintMode::Paper ? "paper" : "per-face"; }
const char* to_string(ObjectiveForm f) { return f == ObjectiveForm::Linear ? "linear" : "quadratic"; }
const char* to_string(ObjectiveKind k) { return k == ObjectiveKind::Paper ? "paper" : "distortion"; }

namespace {
inline void cross(const double* a, const double* b, double* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
}  // namespace

SphereProblem::SphereProblem(Faces F, Points target, double eps_fraction, ConstraintMode mode, ObjectiveForm form)
    : F_(std::move(F)), target_(std::move(target)), eps_fraction_(eps_fraction), mode_(mode), form_(form) {
  n_ = static_cast<int>(target_.rows());
  if (F_.rows() == 0 || n_ == 0) throw std::invalid_argument("SphereProblem: empty mesh");
  if (!(eps_fraction_ >= 0) || !std::isfinite(eps_fraction_))
    throw std::invalid_argument("SphereProblem: eps must be a finite number >= 0");
  scale_ = static_cast<double>(F_.rows()) / (8.0 * M_PI);

  const auto und = mesh_edges(F_);  // (lo, hi), sorted
  edges_.resize(und.size());
  for (size_t e = 0; e < und.size(); ++e) edges_[e] = {und[e][1], und[e][0]};
  face_edge_.resize(F_.rows());
  face_edge_hi_first_.resize(F_.rows());
  for (Eigen::Index f = 0; f < F_.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F_(f, k), b = F_(f, (k + 1) % 3);
      const std::array<int, 2> key{std::min(a, b), std::max(a, b)};
      const auto it = std::lower_bound(und.begin(), und.end(), key);
      face_edge_[f][k] = static_cast<int>(it - und.begin());
      face_edge_hi_first_[f][k] = a > b;
    }
}

void SphereProblem::set_edge_constraints(std::vector<double> values, std::vector<double> bands) {
  if (values.size() != edges_.size() || bands.size() != edges_.size())
    throw std::invalid_argument("SphereProblem: " + std::to_string(values.size()) + " edge values and " +
                                std::to_string(bands.size()) + " bands for " + std::to_string(edges_.size()) + " edges");
  for (size_t e = 0; e < bands.size(); ++e)
    if (!(bands[e] >= 0) || !std::isfinite(bands[e]) || !std::isfinite(values[e]))
      throw std::invalid_argument("SphereProblem: edge bands must be finite numbers >= 0");
  edge_values_ = std::move(values);
  edge_bands_ = std::move(bands);
}

std::vector<std::array<int, 2>> SphereProblem::edges() const {
  std::vector<std::array<int, 2>> out(edges_.size());
  for (size_t e = 0; e < edges_.size(); ++e) out[e] = {edges_[e][1], edges_[e][0]};
  return out;
}

void SphereProblem::constraint_bounds(double* lower, double* upper, double infinity) const {
  for (int i = 0; i < n_; ++i) lower[i] = upper[i] = 1.0;
  for (int r = 0; r < num_orientation_constraints(); ++r) {
    lower[n_ + r] = eps_fraction_;
    upper[n_ + r] = infinity;
  }
  const int e0 = n_ + num_orientation_constraints();
  for (int e = 0; e < num_edge_constraints(); ++e) {
    lower[e0 + e] = edge_values_[e] - edge_bands_[e];
    upper[e0 + e] = edge_values_[e] + edge_bands_[e];
  }
}

double SphereProblem::paper_term(const double* x) const {
  double f = 0;
  const double* t = target_.data();
  if (form_ == ObjectiveForm::Linear) {
    for (int i = 0; i < 3 * n_; i += 3) f += 1.0 - (t[i] * x[i] + t[i + 1] * x[i + 1] + t[i + 2] * x[i + 2]);
  } else {
    for (int i = 0; i < 3 * n_; ++i) f += 0.5 * (x[i] - t[i]) * (x[i] - t[i]);
  }
  return paper_weight_ * f;
}

void SphereProblem::paper_term_gradient(const double* x, double* grad) const {
  const double* t = target_.data();
  const double w = paper_weight_;
  if (form_ == ObjectiveForm::Linear)
    for (int i = 0; i < 3 * n_; ++i) grad[i] = -t[i] * w;
  else
    for (int i = 0; i < 3 * n_; ++i) grad[i] = (x[i] - t[i]) * w;
}

double SphereProblem::objective(const double* x) const {
  double f = paper_term(x);
  if (kind_ == ObjectiveKind::Distortion)
    for (int k = 0; k < num_faces(); ++k) f += face_distortion(k, x);
  return f;
}

void SphereProblem::objective_gradient(const double* x, double* grad) const {
  paper_term_gradient(x, grad);
  if (kind_ != ObjectiveKind::Distortion) return;
  double g[9];
  for (int k = 0; k < num_faces(); ++k) {
    if (!std::isfinite(face_distortion(k, x, g))) continue;
    for (int c = 0; c < 3; ++c)
      for (int d = 0; d < 3; ++d) grad[3 * F_(k, c) + d] += g[3 * c + d];
  }
}

void SphereProblem::set_distortion_objective(const Points& rest, double lambda) {
  if (rest.rows() != n_)
    throw std::invalid_argument("SphereProblem: " + std::to_string(rest.rows()) + " rest positions for " +
                                std::to_string(n_) + " vertices");
  if (!(lambda >= 0) || !std::isfinite(lambda))
    throw std::invalid_argument("SphereProblem: the distortion objective's lambda must be a finite number >= 0");
  const int m = num_faces();
  std::vector<std::array<double, 7>> rd(static_cast<size_t>(m));
  double total = 0;
  for (int f = 0; f < m; ++f) {
    const Eigen::Vector3d a = rest.row(F_(f, 0)), b = rest.row(F_(f, 1)), c = rest.row(F_(f, 2));
    const Eigen::Vector3d e1 = b - a, e2 = c - a;
    const double l1 = e1.norm(), area2 = e1.cross(e2).norm();
    if (!(area2 > 0) || !std::isfinite(area2))
      throw std::invalid_argument("SphereProblem: input face " + std::to_string(f) +
                                  " has zero area; the distortion objective needs every face non-degenerate");
    // face-local 2D coordinates: a = (0, 0), b = (l1, 0), c = (e2 . e1 / l1, area2 / l1)
    const double bx = l1, cx = e2.dot(e1) / l1, cy = area2 / l1;
    // Dm = [[bx, cx], [0, cy]] (columns b - a, c - a); J = [v_b - v_a, v_c - v_a] Dm^-1
    const double i00 = 1 / bx, i01 = -cx / (bx * cy), i11 = 1 / cy;  // Dm^-1 = [[i00, i01], [0, i11]]
    auto& r = rd[static_cast<size_t>(f)];
    r[0] = 0.5 * area2;
    r[3] = i00, r[4] = i01;  // w_b = row 0 of Dm^-1
    r[5] = 0, r[6] = i11;    // w_c = row 1
    r[1] = -(r[3] + r[5]), r[2] = -(r[4] + r[6]);
    total += r[0];
  }
  // scale the mesh to total area 4 pi: areas x k, J x 1 / sqrt(k)
  const double k = 4 * M_PI / total, sk = 1 / std::sqrt(k);
  for (auto& r : rd) {
    r[0] *= k;
    for (int q = 1; q < 7; ++q) r[q] *= sk;
  }
  rest_ = std::move(rd);
  kind_ = ObjectiveKind::Distortion;
  lambda_ = lambda;
  paper_weight_ = lambda * 4 * M_PI / n_;
}

double SphereProblem::face_distortion(int f, const double* x, double* g9, double* h81) const {
  const auto& r = rest_[static_cast<size_t>(f)];
  const double* v[3] = {x + 3 * F_(f, 0), x + 3 * F_(f, 1), x + 3 * F_(f, 2)};
  const double w[3][2] = {{r[1], r[2]}, {r[3], r[4]}, {r[5], r[6]}};
  double j[6];  // j1 = j[0..2], j2 = j[3..5]
  for (int c = 0; c < 2; ++c)
    for (int d = 0; d < 3; ++d) j[3 * c + d] = w[0][c] * v[0][d] + w[1][c] * v[1][d] + w[2][c] * v[2][d];
  const double* j1 = j;
  const double* j2 = j + 3;
  const double a = j1[0] * j1[0] + j1[1] * j1[1] + j1[2] * j1[2];
  const double b = j2[0] * j2[0] + j2[1] * j2[1] + j2[2] * j2[2];
  const double cd = j1[0] * j2[0] + j1[1] * j2[1] + j1[2] * j2[2];
  const double P = a + b, Q = a * b - cd * cd, A = r[0];
  if (!(Q > 0)) return std::numeric_limits<double>::infinity();
  const double value = A * P * (1 + 1 / Q);
  if (!g9) return value;
  Eigen::Matrix<double, 6, 1> dP, dQ;
  for (int d = 0; d < 3; ++d) {
    dP[d] = 2 * j1[d], dP[3 + d] = 2 * j2[d];
    dQ[d] = 2 * b * j1[d] - 2 * cd * j2[d];
    dQ[3 + d] = 2 * a * j2[d] - 2 * cd * j1[d];
  }
  const Eigen::Matrix<double, 6, 1> dE = A * ((1 + 1 / Q) * dP - (P / (Q * Q)) * dQ);
  // x -> J: dJ[3c + d] / dx[3k + d] = w[k][c]
  for (int k = 0; k < 3; ++k)
    for (int d = 0; d < 3; ++d) g9[3 * k + d] = w[k][0] * dE[d] + w[k][1] * dE[3 + d];
  if (!h81) return value;
  Eigen::Matrix<double, 6, 6> d2Q;
  const Eigen::Map<const Eigen::Vector3d> J1(j1), J2(j2);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  d2Q.block<3, 3>(0, 0) = 2 * b * I - 2 * J2 * J2.transpose();
  d2Q.block<3, 3>(3, 3) = 2 * a * I - 2 * J1 * J1.transpose();
  d2Q.block<3, 3>(0, 3) = 4 * J1 * J2.transpose() - 2 * J2 * J1.transpose() - 2 * cd * I;
  d2Q.block<3, 3>(3, 0) = d2Q.block<3, 3>(0, 3).transpose();
  Eigen::Matrix<double, 6, 6> d2E = (2 * (1 + 1 / Q)) * Eigen::Matrix<double, 6, 6>::Identity();
  d2E -= (dP * dQ.transpose() + dQ * dP.transpose()) / (Q * Q);
  d2E -= (P / (Q * Q)) * d2Q;
  d2E += (2 * P / (Q * Q * Q)) * dQ * dQ.transpose();
  d2E *= A;
  for (int k = 0; k < 3; ++k)
    for (int l = 0; l < 3; ++l)
      for (int d = 0; d < 3; ++d)
        for (int e = 0; e < 3; ++e) {
          double h = 0;
          for (int c = 0; c < 2; ++c)
            for (int c2 = 0; c2 < 2; ++c2) h += w[k][c] * w[l][c2] * d2E(3 * c + d, 3 * c2 + e);
          h81[9 * (3 * k + d) + 3 * l + e] = h;
        }
  return value;
}

void SphereProblem::face_dets(const double* x, double* dets) const {
  for (Eigen::Index f = 0; f < F_.rows(); ++f)
    dets[f] = det3(x + 3 * F_(f, 0), x + 3 * F_(f, 1), x + 3 * F_(f, 2));
}

void SphereProblem::constraints(const double* x, double* g) const {
  for (int i = 0; i < n_; ++i) {
    const double* v = x + 3 * i;
    g[i] = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  }
  double* go = g + n_;
  for (Eigen::Index f = 0; f < F_.rows(); ++f) {
    const double *a = x + 3 * F_(f, 0), *b = x + 3 * F_(f, 1), *c = x + 3 * F_(f, 2);
    if (mode_ == ConstraintMode::PerFace) {
      go[f] = scale_ * det3(a, b, c);
    } else {  // the paper's three formulas: (b x c).a, (c x a).b, (a x b).c
      double t[3];
      cross(b, c, t);
      go[3 * f] = scale_ * (t[0] * a[0] + t[1] * a[1] + t[2] * a[2]);
      cross(c, a, t);
      go[3 * f + 1] = scale_ * (t[0] * b[0] + t[1] * b[1] + t[2] * b[2]);
      cross(a, b, t);
      go[3 * f + 2] = scale_ * (t[0] * c[0] + t[1] * c[1] + t[2] * c[2]);
    }
  }
  double* ge = g + n_ + num_orientation_constraints();
  for (int e = 0; e < num_edge_constraints(); ++e) {
    const double *a = x + 3 * edges_[e][0], *b = x + 3 * edges_[e][1];
    ge[e] = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  }
}

void SphereProblem::jacobian_structure(int* rows, int* cols) const {
  int k = 0;
  for (int i = 0; i < n_; ++i)
    for (int d = 0; d < 3; ++d) rows[k] = i, cols[k++] = 3 * i + d;
  const int rpf = rows_per_face();
  for (Eigen::Index f = 0; f < F_.rows(); ++f)
    for (int r = 0; r < rpf; ++r) {
      const int row = n_ + rpf * static_cast<int>(f) + r;
      for (int c = 0; c < 3; ++c)
        for (int d = 0; d < 3; ++d) rows[k] = row, cols[k++] = 3 * F_(f, c) + d;
    }
  const int e0 = n_ + num_orientation_constraints();
  for (int e = 0; e < num_edge_constraints(); ++e)
    for (int end = 0; end < 2; ++end)
      for (int d = 0; d < 3; ++d) rows[k] = e0 + e, cols[k++] = 3 * edges_[e][end] + d;
}

void SphereProblem::jacobian_values(const double* x, double* values) const {
  int k = 0;
  for (int i = 0; i < 3 * n_; ++i) values[k++] = 2.0 * x[i];
  const int rpf = rows_per_face();
  for (Eigen::Index f = 0; f < F_.rows(); ++f) {
    const double *a = x + 3 * F_(f, 0), *b = x + 3 * F_(f, 1), *c = x + 3 * F_(f, 2);
    double g[9];
    cross(b, c, g);
    cross(c, a, g + 3);
    cross(a, b, g + 6);
    for (int r = 0; r < rpf; ++r)
      for (int q = 0; q < 9; ++q) values[k++] = scale_ * g[q];
  }
  for (int e = 0; e < num_edge_constraints(); ++e) {  // d(v_i . v_j)/dv_i = v_j and back
    const double *a = x + 3 * edges_[e][0], *b = x + 3 * edges_[e][1];
    for (int d = 0; d < 3; ++d) values[k++] = b[d];
    for (int d = 0; d < 3; ++d) values[k++] = a[d];
  }
}

void SphereProblem::hessian_structure(int* rows, int* cols) const {
  int k = 0;
  for (int i = 0; i < 3 * n_; ++i) rows[k] = i, cols[k++] = i;
  static constexpr int R[6] = {0, 0, 1, 1, 2, 2}, C[6] = {1, 2, 0, 2, 0, 1};
  for (const auto& e : edges_)
    for (int q = 0; q < 6; ++q) rows[k] = 3 * e[0] + R[q], cols[k++] = 3 * e[1] + C[q];
  if (has_edge_constraints())
    for (const auto& e : edges_)
      for (int d = 0; d < 3; ++d) rows[k] = 3 * e[0] + d, cols[k++] = 3 * e[1] + d;
  if (kind_ == ObjectiveKind::Distortion) {
    static constexpr int VR[3] = {1, 2, 2}, VC[3] = {0, 0, 1};
    for (int i = 0; i < n_; ++i)
      for (int q = 0; q < 3; ++q) rows[k] = 3 * i + VR[q], cols[k++] = 3 * i + VC[q];
    for (const auto& e : edges_)
      for (int d = 0; d < 3; ++d) rows[k] = 3 * e[0] + d, cols[k++] = 3 * e[1] + d;
  }
}

void SphereProblem::hessian_values(const double* x, double sigma, const double* lambda, double* values) const {
  const double hf = form_ == ObjectiveForm::Quadratic ? sigma * paper_weight_ : 0.0;  // Hf = I or 0
  for (int i = 0; i < n_; ++i) values[3 * i] = values[3 * i + 1] = values[3 * i + 2] = hf + 2.0 * lambda[i];
  double* off = values + 3 * n_;
  std::fill(off, off + 6 * edges_.size(), 0.0);
  const int rpf = rows_per_face();
  const double* lo = lambda + n_;
  for (Eigen::Index f = 0; f < F_.rows(); ++f) {
    double l = 0;
    for (int r = 0; r < rpf; ++r) l += lo[rpf * f + r];
    l *= scale_;
    if (l == 0) continue;
    for (int k = 0; k < 3; ++k) {
      // H_ab = d2 det / dv_a dv_b = -[v_c]_x for the corner pair (a, b) = (F(f,k), F(f,k+1)),
      // stored in the block (hi, lo); when b is the hi end the block is H_ba = H_ab^T = [v_c]_x.
      const double* w = x + 3 * F_(f, (k + 2) % 3);
      const double s = face_edge_hi_first_[f][k] ? l : -l;
      double* blk = off + 6 * face_edge_[f][k];
      // entries (0,1),(0,2),(1,0),(1,2),(2,0),(2,1) of -[w]_x
      blk[0] += s * w[2];
      blk[1] -= s * w[1];
      blk[2] -= s * w[2];
      blk[3] += s * w[0];
      blk[4] += s * w[1];
      blk[5] -= s * w[0];
    }
  }
  if (has_edge_constraints()) {
    const double* le = lambda + n_ + num_orientation_constraints();
    double* diag = off + 6 * edges_.size();
    for (int e = 0; e < num_edge_constraints(); ++e) diag[3 * e] = diag[3 * e + 1] = diag[3 * e + 2] = le[e];
  }
  if (kind_ == ObjectiveKind::Distortion) {
    // sigma x the faces' 9x9 Hessians, scattered into the vertex and edge blocks (the edge blocks'
    // off-diagonal entries are the ones above, the rest is appended)
    double* vo = off + (has_edge_constraints() ? 9 : 6) * edges_.size();  // vertex off-diagonals
    double* ed = vo + 3 * n_;                                                 // edge diagonals
    std::fill(vo, vo + 3 * n_ + 3 * edges_.size(), 0.0);
    static constexpr int OFF[3][3] = {{-1, 0, 1}, {2, -1, 3}, {4, 5, -1}};  // (R, C) -> index of the 6
    double g[9], h[81];
    for (int f = 0; f < num_faces(); ++f) {
      if (!std::isfinite(face_distortion(f, x, g, h))) continue;
      for (int p = 0; p < 3; ++p) {
        const int i = F_(f, p);
        for (int d = 0; d < 3; ++d) {
          values[3 * i + d] += sigma * h[9 * (3 * p + d) + 3 * p + d];
          for (int e = 0; e < d; ++e) vo[3 * i + (d == 1 ? 0 : e + 1)] += sigma * h[9 * (3 * p + d) + 3 * p + e];
        }
        // the edge (F(f,p), F(f,p+1)): block (hi, lo)
        const int q = (p + 1) % 3, ei = face_edge_[f][p];
        const bool p_hi = face_edge_hi_first_[f][p];
        const int ph = p_hi ? p : q, pl = p_hi ? q : p;
        for (int R = 0; R < 3; ++R)
          for (int C = 0; C < 3; ++C) {
            const double v = sigma * h[9 * (3 * ph + R) + 3 * pl + C];
            if (R == C)
              ed[3 * ei + R] += v;
            else
              off[6 * ei + OFF[R][C]] += v;
          }
      }
    }
  }
}

}  // namespace sm
