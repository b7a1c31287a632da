#include "problem.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sm {

const char* to_string(ConstraintMode m) { return m == ConstraintMode::Paper ? "paper" : "per-face"; }
const char* to_string(ObjectiveForm f) { return f == ObjectiveForm::Linear ? "linear" : "quadratic"; }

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

double SphereProblem::objective(const double* x) const {
  double f = 0;
  const double* t = target_.data();
  if (form_ == ObjectiveForm::Linear) {
    for (int i = 0; i < 3 * n_; i += 3) f += 1.0 - (t[i] * x[i] + t[i + 1] * x[i + 1] + t[i + 2] * x[i + 2]);
  } else {
    for (int i = 0; i < 3 * n_; ++i) f += 0.5 * (x[i] - t[i]) * (x[i] - t[i]);
  }
  return f;
}

void SphereProblem::objective_gradient(const double* x, double* grad) const {
  const double* t = target_.data();
  if (form_ == ObjectiveForm::Linear)
    for (int i = 0; i < 3 * n_; ++i) grad[i] = -t[i];
  else
    for (int i = 0; i < 3 * n_; ++i) grad[i] = x[i] - t[i];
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
}

void SphereProblem::hessian_values(const double* x, double sigma, const double* lambda, double* values) const {
  const double hf = form_ == ObjectiveForm::Quadratic ? sigma : 0.0;  // Hf = I or 0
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
}

}  // namespace sm
