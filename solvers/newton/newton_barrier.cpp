#include "newton_barrier.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace sm::newton {
namespace {

inline void cross(const double* a, const double* b, double* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
inline double dot(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Face loops are split into a fixed number of chunks, run in parallel and reduced in chunk
// order, so that sums do not depend on the number of threads.
constexpr int kChunks = 64;
// Below this many faces the loops run serially (thread start-up costs more than they save).
constexpr int kParallelFaces = 4000;
inline void chunk_range(int m, int c, int& lo, int& hi) {
  lo = static_cast<int>(static_cast<long long>(m) * c / kChunks);
  hi = static_cast<int>(static_cast<long long>(m) * (c + 1) / kChunks);
}

// Per face: the slack D = s det - eps_w, the tangent gradient G of s det (6) and K = s (det I - T)
// (36); the Hessian block of -log D is G G^T / D^2 + K / D.
constexpr int kFaceBlock = 1 + 6 + 36;
constexpr int kG = 1, kK = 7;
// Distortion objective, per face: the projected 6x6 block, the exact one, the tangent gradient.
constexpr int kObjBlock = 36 + 36 + 6;

}  // namespace

void tangent_bases(const double* x, int n, double* E) {
  for (int i = 0; i < n; ++i) {
    const double* v = x + 3 * i;
    double* e1 = E + 6 * i;
    double* e2 = e1 + 3;
    // the coordinate axis least aligned with v
    const double ax = std::abs(v[0]), ay = std::abs(v[1]), az = std::abs(v[2]);
    double a[3] = {0, 0, 0};
    if (ax <= ay && ax <= az)
      a[0] = 1;
    else if (ay <= az)
      a[1] = 1;
    else
      a[2] = 1;
    cross(v, a, e1);  // e1 = v x a / |v x a|
    const double l = std::sqrt(dot(e1, e1));
    e1[0] /= l, e1[1] /= l, e1[2] /= l;
    cross(v, e1, e2);  // e2 = v x e1, so e1 x e2 = v
  }
}

void retract(const double* x, const double* E, const double* p, double t, int n, double* y) {
  for (int i = 0; i < n; ++i) {
    const double* v = x + 3 * i;
    const double* e1 = E + 6 * i;
    const double* e2 = e1 + 3;
    const double a = t * p[2 * i], b = t * p[2 * i + 1];
    double w[3] = {v[0] + a * e1[0] + b * e2[0], v[1] + a * e1[1] + b * e2[1], v[2] + a * e1[2] + b * e2[2]};
    const double l = std::sqrt(dot(w, w));
    y[3 * i] = w[0] / l, y[3 * i + 1] = w[1] / l, y[3 * i + 2] = w[2] / l;
  }
}

double first_positive_root(double c0, double c1, double c2, double c3, double t_cap) {
  const double T = t_cap;
  // Cheap exclusion: a lower bound of q on [0, T].
  const double lb = c0 + std::min(0.0, c1) * T + std::min(0.0, c2) * T * T + std::min(0.0, c3) * T * T * T;
  if (lb > 0) return T;
  auto q = [&](double t) { return ((c3 * t + c2) * t + c1) * t + c0; };
  // Split [0, T] at the roots of q' = 3 c3 t^2 + 2 c2 t + c1, so that q is monotone on each piece.
  double br[4];
  int nb = 0;
  const double a = 3 * c3, b = 2 * c2, c = c1;
  if (a == 0) {
    if (b != 0) br[nb++] = -c / b;
  } else {
    const double disc = b * b - 4 * a * c;
    if (disc >= 0) {
      const double sq = std::sqrt(disc);
      const double qq = -0.5 * (b + std::copysign(sq, b));
      br[nb++] = qq / a;
      if (qq != 0) br[nb++] = c / qq;
    }
  }
  double pts[4];
  int np = 0;
  for (int k = 0; k < nb; ++k)
    if (br[k] > 0 && br[k] < T && std::isfinite(br[k])) pts[np++] = br[k];
  if (np == 2 && pts[1] < pts[0]) std::swap(pts[0], pts[1]);
  pts[np++] = T;
  double lo = 0;
  for (int k = 0; k < np; ++k) {
    double hi = pts[k];
    if (!(q(hi) > 0)) {
      // q(lo) > 0 >= q(hi), q monotone on [lo, hi]: bisection, keeping q(lo) > 0.
      for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (q(mid) > 0)
          lo = mid;
        else
          hi = mid;
      }
      return lo;
    }
    lo = hi;
  }
  return T;
}

BarrierModel::BarrierModel(const SphereProblem& problem)
    : p_(problem), n_(problem.num_vertices()), m_(problem.num_faces()), s_(problem.orientation_scale()) {
  const Faces& F = p_.faces();
  const int N = 2 * n_;
  std::vector<Eigen::Triplet<double>> trip;
  const auto edges = mesh_edges(F);
  trip.reserve(3 * n_ + 4 * edges.size());
  for (int i = 0; i < n_; ++i) {
    trip.emplace_back(2 * i, 2 * i, 0.0);
    trip.emplace_back(2 * i + 1, 2 * i, 0.0);
    trip.emplace_back(2 * i + 1, 2 * i + 1, 0.0);
  }
  for (const auto& e : edges) {
    const int hi = std::max(e[0], e[1]), lo = std::min(e[0], e[1]);
    for (int al = 0; al < 2; ++al)
      for (int be = 0; be < 2; ++be) trip.emplace_back(2 * hi + al, 2 * lo + be, 0.0);
  }
  pattern_.resize(N, N);
  pattern_.setFromTriplets(trip.begin(), trip.end());
  pattern_.makeCompressed();

  const int* outer = pattern_.outerIndexPtr();
  const int* inner = pattern_.innerIndexPtr();
  auto pos = [&](int r, int c) -> int {
    const int* b = inner + outer[c];
    const int* e = inner + outer[c + 1];
    const int* it = std::lower_bound(b, e, r);
    return (it != e && *it == r) ? static_cast<int>(it - inner) : -1;
  };
  diag_pos_.resize(n_);
  for (int i = 0; i < n_; ++i)
    diag_pos_[i] = {pos(2 * i, 2 * i), pos(2 * i + 1, 2 * i), pos(2 * i + 1, 2 * i + 1)};
  // For every stored entry q, the flat positions f * 36 + (6 K + L) of the face block entries
  // that sum to it (each face contributes every lower-triangle entry of its block once).
  std::vector<int> face_pos(static_cast<size_t>(m_) * 36);
  gather_ptr_.assign(pattern_.nonZeros() + 1, 0);
  for (int f = 0; f < m_; ++f)
    for (int K = 0; K < 6; ++K)
      for (int L = 0; L < 6; ++L) {
        const int r = 2 * F(f, K / 2) + K % 2, c = 2 * F(f, L / 2) + L % 2;
        const int q = r >= c ? pos(r, c) : -1;
        face_pos[static_cast<size_t>(f) * 36 + 6 * K + L] = q;
        if (q >= 0) ++gather_ptr_[q + 1];
      }
  for (size_t q = 1; q < gather_ptr_.size(); ++q) gather_ptr_[q] += gather_ptr_[q - 1];
  gather_src_.resize(gather_ptr_.back());
  std::vector<int> fill(gather_ptr_.begin(), gather_ptr_.end() - 1);
  for (size_t k = 0; k < face_pos.size(); ++k)
    if (face_pos[k] >= 0) gather_src_[fill[face_pos[k]]++] = static_cast<int>(k);
}

double BarrierModel::min_scaled_det(const double* y) const {
  const Faces& F = p_.faces();
  double part[kChunks];
#pragma omp parallel for schedule(static) if (m_ >= kParallelFaces)
  for (int c = 0; c < kChunks; ++c) {
    int lo, hi;
    chunk_range(m_, c, lo, hi);
    double mn = std::numeric_limits<double>::infinity();
    for (int f = lo; f < hi; ++f) mn = std::min(mn, det3(y + 3 * F(f, 0), y + 3 * F(f, 1), y + 3 * F(f, 2)));
    part[c] = mn;
  }
  double mn = std::numeric_limits<double>::infinity();
  for (int c = 0; c < kChunks; ++c) mn = std::min(mn, part[c]);
  return s_ * mn;
}

double BarrierModel::value(const double* y, double mu, double eps_w, double* f_out, double* min_sdet_out) const {
  const Faces& F = p_.faces();
  double part[kChunks], pmin[kChunks];
  bool bad[kChunks];
#pragma omp parallel for schedule(static) if (m_ >= kParallelFaces)
  for (int c = 0; c < kChunks; ++c) {
    int lo, hi;
    chunk_range(m_, c, lo, hi);
    double sum = 0, mn = std::numeric_limits<double>::infinity();
    bool b = false;
    for (int f = lo; f < hi; ++f) {
      const double sd = s_ * det3(y + 3 * F(f, 0), y + 3 * F(f, 1), y + 3 * F(f, 2));
      mn = std::min(mn, sd);
      const double D = sd - eps_w;
      if (!(D > 0)) {
        b = true;
        continue;
      }
      sum -= std::log(D);
    }
    part[c] = sum, pmin[c] = mn, bad[c] = b;
  }
  double B = 0, mn = std::numeric_limits<double>::infinity();
  bool infeasible = false;
  for (int c = 0; c < kChunks; ++c) B += part[c], mn = std::min(mn, pmin[c]), infeasible |= bad[c];
  const double f = p_.objective(y);
  if (f_out) *f_out = f;
  if (min_sdet_out) *min_sdet_out = mn;
  if (infeasible || !std::isfinite(f)) return std::numeric_limits<double>::infinity();
  return f + mu * B;
}

void BarrierModel::derivatives(const double* x, const double* E, double eps_w, bool project, double* gf, double* gb,
                               double* hf, double* hb) const {
  // Objective part: gradient E_i^T df_i, Hessian (d2f - v_i . df_i) I_2 (d2f = 1 or 0).
  // With the distortion objective: this for the paper's term (paper_term_gradient, weighted),
  // and the faces' energy below.
  const bool distortion = p_.objective_kind() == ObjectiveKind::Distortion;
  std::vector<double> df(3 * n_);
  if (distortion)
    p_.paper_term_gradient(x, df.data());
  else
    p_.objective_gradient(x, df.data());
  const double d2f = distortion ? p_.paper_term_curvature()
                                : p_.objective_form() == ObjectiveForm::Quadratic ? 1.0 : 0.0;
  for (int i = 0; i < n_; ++i) {
    const double* g = df.data() + 3 * i;
    gf[2 * i] = dot(E + 6 * i, g);
    gf[2 * i + 1] = dot(E + 6 * i + 3, g);
    const double h = d2f - dot(x + 3 * i, g);
    hf[i] = project ? std::max(h, 0.0) : h;
  }
  const Faces& F = p_.faces();
  if (distortion) objective_faces(x, E, gf);

  // Barrier part (mu = 1), face by face, in parallel into scratch_.
  scratch_.resize(static_cast<size_t>(m_) * kFaceBlock);
  double* S = scratch_.data();
  const double s = s_;
#pragma omp parallel for schedule(static) if (m_ >= kParallelFaces)
  for (int f = 0; f < m_; ++f) {
    const int ia = F(f, 0), ib = F(f, 1), ic = F(f, 2);
    const double* P[3] = {x + 3 * ia, x + 3 * ib, x + 3 * ic};
    const double* e[3][2] = {{E + 6 * ia, E + 6 * ia + 3}, {E + 6 * ib, E + 6 * ib + 3}, {E + 6 * ic, E + 6 * ic + 3}};
    double* out = S + static_cast<size_t>(f) * kFaceBlock;
    double dd[3][3];  // d(det)/dv_k
    cross(P[1], P[2], dd[0]);
    cross(P[2], P[0], dd[1]);
    cross(P[0], P[1], dd[2]);
    const double det = dot(P[0], dd[0]);
    const double D = s * det - eps_w;
    Eigen::Matrix<double, 6, 1> G;  // tangent gradient of s det
    for (int k = 0; k < 3; ++k)
      for (int al = 0; al < 2; ++al) G[2 * k + al] = s * dot(e[k][al], dd[k]);
    // K = s (det I - T); T: block (k, l), k != l, entry (al, be) = det with slot k <- e_al^k,
    // slot l <- e_be^l.
    Eigen::Matrix<double, 6, 6> K;
    K.setZero();
    for (int k = 0; k < 3; ++k) {
      const int l = (k + 1) % 3, o = (k + 2) % 3;  // cyclic: det(.., .., P[o]) with slots k, l, o in order
      for (int be = 0; be < 2; ++be) {
        double w[3];
        cross(e[l][be], P[o], w);  // det(u, e_be^l, P[o]) = u . (e_be^l x P[o])
        for (int al = 0; al < 2; ++al) {
          const double t = dot(e[k][al], w);
          K(2 * k + al, 2 * l + be) = K(2 * l + be, 2 * k + al) = -s * t;
        }
      }
    }
    K.diagonal().array() += s * det;
    out[0] = D;
    for (int q = 0; q < 6; ++q) out[kG + q] = G[q];
    for (int q = 0; q < 36; ++q) out[kK + q] = K(q / 6, q % 6);
  }

  clipped_barrier_gradient(-std::numeric_limits<double>::infinity(), gb);  // no clipping: -sum G / c
  if (hb) assemble(project ? HessianMode::Projected : HessianMode::Exact, 1.0, nullptr, hb);
}

void BarrierModel::objective_faces(const double* x, const double* E, double* gf) const {
  const Faces& F = p_.faces();
  obj_.resize(static_cast<size_t>(m_) * kObjBlock);
  double* O = obj_.data();
  double part[kChunks];
#pragma omp parallel for schedule(static) if (m_ >= kParallelFaces)
  for (int c = 0; c < kChunks; ++c) {
    int lo, hi;
    chunk_range(m_, c, lo, hi);
    double tr = 0;
    double g9[9], h81[81];
    for (int f = lo; f < hi; ++f) {
      double* out = O + static_cast<size_t>(f) * kObjBlock;  // projected block, exact block, gradient
      if (!std::isfinite(p_.face_distortion(f, x, g9, h81))) {  // not reached at a feasible point
        std::fill(out, out + kObjBlock, 0.0);
        continue;
      }
      const int iv[3] = {F(f, 0), F(f, 1), F(f, 2)};
      Eigen::Matrix<double, 9, 6> Eb = Eigen::Matrix<double, 9, 6>::Zero();  // blockdiag(E_a, E_b, E_c)
      for (int k = 0; k < 3; ++k)
        for (int al = 0; al < 2; ++al)
          for (int d = 0; d < 3; ++d) Eb(3 * k + d, 2 * k + al) = E[6 * iv[k] + 3 * al + d];
      const Eigen::Map<const Eigen::Matrix<double, 9, 9, Eigen::RowMajor>> H9(h81);
      const Eigen::Map<const Eigen::Matrix<double, 9, 1>> G9(g9);
      Eigen::Matrix<double, 6, 6> M = Eb.transpose() * H9 * Eb;
      for (int k = 0; k < 3; ++k) {
        const double curv = dot(x + 3 * iv[k], g9 + 3 * k);  // the curvature term -(v . dh) I_2
        M(2 * k, 2 * k) -= curv, M(2 * k + 1, 2 * k + 1) -= curv;
      }
      Eigen::Map<Eigen::Matrix<double, 6, 6>> Mo(out), Mx(out + 36);
      Eigen::Map<Eigen::Matrix<double, 6, 1>> Go(out + 72);
      Mx = M;
      Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(M);
      if (llt.info() != Eigen::Success) {
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(M);
        M = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).asDiagonal() * es.eigenvectors().transpose();
      }
      Mo = M;
      Go.noalias() = Eb.transpose() * G9;
      tr += M.trace();
    }
    part[c] = tr;
  }
  double tr = 0;
  for (int c = 0; c < kChunks; ++c) tr += part[c];
  obj_curv_ = tr / (2.0 * n_);
  for (int f = 0; f < m_; ++f) {
    const double* gq = O + static_cast<size_t>(f) * kObjBlock + 72;
    for (int q = 0; q < 6; ++q) gf[2 * F(f, q / 2) + q % 2] += gq[q];
  }
}

int BarrierModel::assemble(HessianMode mode, double mu, const double* cap, double* hb, const double* z) const {
  const double* S = scratch_.data();
  blocks_.resize(static_cast<size_t>(m_) * 36);
  double* Bk = blocks_.data();
  int modified = 0;
#pragma omp parallel for schedule(static) reduction(+ : modified) if (m_ >= kParallelFaces)
  for (int f = 0; f < m_; ++f) {
    const double* in = S + static_cast<size_t>(f) * kFaceBlock;
    const double D = in[0];
    Eigen::Map<const Eigen::Matrix<double, 6, 1>> G(in + kG);
    Eigen::Map<const Eigen::Matrix<double, 6, 6>> K(in + kK);
    Eigen::Map<Eigen::Matrix<double, 6, 6>> M(Bk + static_cast<size_t>(f) * 36);
    const double wk = z ? z[f] : mu / D, wg = wk / D;
    const bool project = mode == HessianMode::Projected || mode == HessianMode::Absolute;
    if (!project && mode == HessianMode::Capped && cap && wk > cap[f]) {
      // (mu/D) K+ + cap K-: the negative curvature weighted by the capped multiplier.
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(K);
      Eigen::Matrix<double, 6, 1> lam = es.eigenvalues();
      for (int q = 0; q < 6; ++q) lam[q] *= lam[q] > 0 ? wk : cap[f];
      M.noalias() = es.eigenvectors() * lam.asDiagonal() * es.eigenvectors().transpose();
      M.noalias() += wg * G * G.transpose();
      ++modified;
      continue;
    }
    M.noalias() = wg * G * G.transpose() + wk * K;
    if (project) {
      Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(M);
      if (llt.info() == Eigen::Success) continue;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(M);
      const Eigen::Matrix<double, 6, 1> lam = mode == HessianMode::Absolute
                                                  ? Eigen::Matrix<double, 6, 1>(es.eigenvalues().cwiseAbs())
                                                  : Eigen::Matrix<double, 6, 1>(es.eigenvalues().cwiseMax(0.0));
      M.noalias() = es.eigenvectors() * lam.asDiagonal() * es.eigenvectors().transpose();
      ++modified;
    }
  }
  // Gather (each matrix entry sums its faces' block entries): no write conflicts, so parallel.
  const int nz = nnz();
#pragma omp parallel for schedule(static) if (m_ >= kParallelFaces)
  for (int q = 0; q < nz; ++q) {
    double v = 0;
    for (int k = gather_ptr_[q]; k < gather_ptr_[q + 1]; ++k) v += Bk[gather_src_[k]];
    hb[q] = v;
  }
  if (p_.objective_kind() == ObjectiveKind::Distortion) {  // + the energy's face blocks
    // projected with the barrier's (Projected, Absolute), else exact
    const bool proj = obj_projected_ || mode == HessianMode::Projected || mode == HessianMode::Absolute;
    const double* O = obj_.data() + (proj ? 0 : 36);
#pragma omp parallel for schedule(static) if (m_ >= kParallelFaces)
    for (int q = 0; q < nz; ++q) {
      double v = 0;
      for (int k = gather_ptr_[q]; k < gather_ptr_[q + 1]; ++k) {
        const int src = gather_src_[k];
        v += O[static_cast<size_t>(src / 36) * kObjBlock + src % 36];
      }
      hb[q] += v;
    }
  }
  return modified;
}

int BarrierModel::projected(const double* hf_exact, double* hf, double* hb) const {
  for (int i = 0; i < n_; ++i) hf[i] = std::max(hf_exact[i], 0.0);
  return assemble(HessianMode::Projected, 1.0, nullptr, hb);
}

void BarrierModel::face_coupling(double* out) const {
  const double* Bk = blocks_.data();
  for (int f = 0; f < m_; ++f) {
    const double* in = Bk + static_cast<size_t>(f) * 36;
    double mx = 0;
    for (int K = 0; K < 6; ++K)
      for (int L = 0; L < 6; ++L)
        if (K / 2 != L / 2) mx = std::max(mx, std::abs(in[6 * K + L]));
    out[f] = mx;
  }
}

void BarrierModel::slack_derivative(const double* p, double* dc) const {
  const Faces& F = p_.faces();
  for (int f = 0; f < m_; ++f) {
    const double* in = scratch_.data() + static_cast<size_t>(f) * kFaceBlock;
    double d = 0;
    for (int q = 0; q < 6; ++q) d += in[kG + q] * p[2 * F(f, q / 2) + q % 2];
    dc[f] = d;
  }
}

void BarrierModel::clipped_barrier_gradient(double c_min, double* gb) const {
  const Faces& F = p_.faces();
  std::fill(gb, gb + 2 * n_, 0.0);
  for (int f = 0; f < m_; ++f) {
    const double* in = scratch_.data() + static_cast<size_t>(f) * kFaceBlock;
    const double c = std::max(in[0], c_min);
    for (int q = 0; q < 6; ++q) gb[2 * F(f, q / 2) + q % 2] -= in[kG + q] / c;
  }
}

void BarrierModel::slacks(double* c) const {
  for (int f = 0; f < m_; ++f) c[f] = scratch_[static_cast<size_t>(f) * kFaceBlock];
}

double BarrierModel::max_step(const double* x, const double* E, const double* p, double eps_w, double t_cap,
                              int* argmin) const {
  std::vector<double> P(3 * n_);
  for (int i = 0; i < n_; ++i)
    for (int d = 0; d < 3; ++d) P[3 * i + d] = p[2 * i] * E[6 * i + d] + p[2 * i + 1] * E[6 * i + 3 + d];
  const Faces& F = p_.faces();
  const double s = s_;
  double part[kChunks];
  int parg[kChunks];
#pragma omp parallel for schedule(static) if (m_ >= kParallelFaces)
  for (int c = 0; c < kChunks; ++c) {
    int lo, hi;
    chunk_range(m_, c, lo, hi);
    double tm = t_cap;
    int am = -1;
    for (int f = lo; f < hi; ++f) {
      const double *a = x + 3 * F(f, 0), *b = x + 3 * F(f, 1), *cc = x + 3 * F(f, 2);
      const double *pa = P.data() + 3 * F(f, 0), *pb = P.data() + 3 * F(f, 1), *pc = P.data() + 3 * F(f, 2);
      const double d0 = det3(a, b, cc);
      const double d1 = det3(pa, b, cc) + det3(a, pb, cc) + det3(a, b, pc);
      const double d2 = det3(pa, pb, cc) + det3(pa, b, pc) + det3(a, pb, pc);
      const double d3 = det3(pa, pb, pc);
      const double t = first_positive_root(s * d0 - eps_w, s * d1, s * d2, s * d3, tm);
      if (t < tm) tm = t, am = f;
    }
    part[c] = tm, parg[c] = am;
  }
  double tm = t_cap;
  int am = -1;
  for (int c = 0; c < kChunks; ++c)
    if (part[c] < tm) tm = part[c], am = parg[c];
  if (argmin) *argmin = am;
  return tm;
}

}  // namespace sm::newton
