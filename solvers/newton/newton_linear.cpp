#include "newton_linear.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "timing.hpp"

#ifdef SM_NEWTON_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

namespace sm::newton {
namespace {

using Clock = std::chrono::steady_clock;
using SpMat = Eigen::SparseMatrix<double>;

// Eigen's simplicial LDL^T (AMD ordering); positive definite when every pivot is positive.
class LdltFactor : public SparseFactor {
 public:
  void analyze(const SpMat& A) override { s_.analyzePattern(A); }
  bool factorize(const SpMat& A) override {
    s_.factorize(A);
    if (s_.info() != Eigen::Success) return false;
    return (s_.vectorD().array() > 0).all();
  }
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override { x = s_.solve(b); }

 private:
  Eigen::SimplicialLDLT<SpMat, Eigen::Lower, Eigen::AMDOrdering<int>> s_;
};

#ifdef SM_NEWTON_HAVE_CHOLMOD
class CholmodFactor : public SparseFactor {
 public:
  CholmodFactor(bool supernodal, const std::string& ordering) {
    s_.cholmod().print = 0;
    s_.cholmod().supernodal = supernodal ? CHOLMOD_SUPERNODAL : CHOLMOD_AUTO;
    if (ordering != "auto") {
      s_.cholmod().nmethods = 1;
      s_.cholmod().method[0].ordering = ordering == "amd"     ? CHOLMOD_AMD
                                        : ordering == "metis" ? CHOLMOD_METIS
                                                              : CHOLMOD_NESDIS;
      s_.cholmod().postorder = 1;
    }
  }
  void analyze(const SpMat& A) override { s_.analyzePattern(A); }
  bool factorize(const SpMat& A) override {
    s_.factorize(A);
    return s_.info() == Eigen::Success;
  }
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override { x = s_.solve(b); }

 private:
  Eigen::CholmodDecomposition<SpMat, Eigen::Lower> s_;
};
#endif

}  // namespace

LinearSolve::LinearSolve(const BarrierModel& model, const Options& opt, bool debug)
    : model_(model), opt_(opt), debug_(debug), n_(model.num_vertices()), H_(model.pattern()) {
  // auto: Eigen's simplicial LDL^T for small meshes (least overhead), CHOLMOD (METIS ordering,
  // supernodal when it pays) from 20000 vertices on.
  name_ = opt.linear_solver;
  if (name_ == "auto") {
#ifdef SM_NEWTON_HAVE_CHOLMOD
    name_ = n_ >= 20000 ? "cholmod" : "ldlt";
#else
    name_ = "ldlt";
#endif
  }
#ifdef SM_NEWTON_HAVE_CHOLMOD
  if (name_ == "cholmod") full_ = std::make_unique<CholmodFactor>(false, opt.ordering);
  if (name_ == "cholmod_supernodal") full_ = std::make_unique<CholmodFactor>(true, opt.ordering);
#endif
  if (!full_) full_ = std::make_unique<LdltFactor>();
  full_->analyze(H_);
  r_.resize(2 * n_), dp_.resize(2 * n_);
  coupling_.resize(model.num_faces());
  sidx_.resize(n_), winv_.resize(n_);
}

double LinearSolve::load(double* hv, const NewtonState& s, const std::vector<double>& hfv) const {
  std::copy(s.hb.begin(), s.hb.end(), hv);
  double sigma = 0;
  for (int i = 0; i < n_; ++i) {
    const auto& dp = model_.diagonal_positions(i);
    hv[dp[0]] += hfv[i], hv[dp[2]] += hfv[i];
    sigma += std::abs(hfv[i]);
  }
  return std::max(sigma / n_ + model_.objective_curvature(), 1e-8);
}

namespace {

// Adds shift to every diagonal entry of the matrix values hv.
void shift_diagonal(const BarrierModel& model, double* hv, double shift) {
  for (int i = 0; i < model.num_vertices(); ++i) {
    const auto& dp = model.diagonal_positions(i);
    hv[dp[0]] += shift, hv[dp[2]] += shift;
  }
}

// The next inertia correction after a failed factorization: from the minimum to 1e-4 or x100, then
// x increase, at most delta_max.
double raised(double delta, double delta_min, double increase, double delta_max) {
  delta = delta <= delta_min ? std::max(1e-4, 100 * delta) : increase * delta;
  return std::min(delta, delta_max);
}

}  // namespace

double LinearSolve::factor(NewtonState& s, const std::vector<double>& hfv, double& delta_last, double max_rel,
                           double floor_rel) {
  const auto t0 = Clock::now();
  double* hv = H_.valuePtr();
  const double sigma = load(hv, s, hfv);
  const double delta_min = opt_.regularization, delta_max = max_rel;
  double delta = delta_last > 0 ? std::max(delta_min, delta_last / opt_.correction_decay) : delta_min;
  delta = std::max(delta, floor_rel);
  double delta_in = 0;  // regularization currently on the diagonal
  double used = -1;
  for (;;) {
    shift_diagonal(model_, hv, (delta - delta_in) * sigma);
    delta_in = delta;
    ++s.fig.factorizations;
    if (full_->factorize(H_)) {
      used = delta;
      break;
    }
    if (delta >= delta_max) break;
    ++s.fig.refactor;
    delta = raised(delta, delta_min, opt_.correction_increase, delta_max);
  }
  if (used >= 0 || max_rel > delta_min) delta_last = used > delta_min ? used : 0;
  s.fig.max_delta = std::max(s.fig.max_delta, used);
  s.fig.t_fact += seconds_since(t0);
  return used;
}

bool LinearSolve::solve(NewtonState& s) {
  const auto t0 = Clock::now();
  full_->solve(-s.g, s.p);
  r_.noalias() = -s.g - H_.selfadjointView<Eigen::Lower>() * s.p;
  full_->solve(r_, dp_);
  if (dp_.allFinite()) s.p += dp_;
  s.lam2 = -s.g.dot(s.p);
  s.fig.t_fact += seconds_since(t0);
  return std::isfinite(s.lam2) && (s.lam2 > 0 || s.g.squaredNorm() == 0);
}

int LinearSolve::strong_set(const std::vector<double>& hfv, double sigma, double& thr) {
  const Faces& F = model_.problem().faces();
  const int m = model_.num_faces();
  int ns = 0;
  thr = opt_.reduced_tol;
  for (;;) {
    std::fill(sidx_.begin(), sidx_.end(), 0);
    for (int i = 0; i < n_; ++i)
      if (hfv[i] <= 0) sidx_[i] = 1;
    for (int k = 0; k < m; ++k)
      if (coupling_[k] > thr * sigma) sidx_[F(k, 0)] = sidx_[F(k, 1)] = sidx_[F(k, 2)] = 1;
    ns = static_cast<int>(std::count(sidx_.begin(), sidx_.end(), 1));
    if (ns <= opt_.reduced_max_fraction * n_ || !(thr > 0) || 3 * thr > opt_.reduced_tol_max) break;
    thr *= 3;
  }
  ns = 0;
  for (int i = 0; i < n_; ++i) sidx_[i] = sidx_[i] ? ns++ : -1;
  return ns;
}

void LinearSolve::analyse_strong(NewtonState& s, int ns) {
  if (hs_ready_ && sidx_ == sidx_prev_) return;
  // H_SS pattern: every stored entry of H between two strong vertices; hs_map_[k] = its position in H.
  const auto t0 = Clock::now();
  const int* outer = H_.outerIndexPtr();
  const int* inner = H_.innerIndexPtr();
  std::vector<Eigen::Triplet<double>> trip;
  for (int j = 0; j < 2 * n_; ++j) {
    const int sj = sidx_[j / 2];
    if (sj < 0) continue;
    for (int q = outer[j]; q < outer[j + 1]; ++q) {
      const int si = sidx_[inner[q] / 2];
      if (si >= 0) trip.emplace_back(2 * si + inner[q] % 2, 2 * sj + j % 2, static_cast<double>(q));
    }
  }
  Hs_.resize(2 * ns, 2 * ns);
  Hs_.setFromTriplets(trip.begin(), trip.end());
  Hs_.makeCompressed();
  hs_map_.resize(Hs_.nonZeros());
  for (Eigen::Index k = 0; k < Hs_.nonZeros(); ++k) hs_map_[k] = static_cast<int>(Hs_.valuePtr()[k]);
  if (ns > 0) {
    if (!strong_) strong_ = std::make_unique<LdltFactor>();
    strong_->analyze(Hs_);
  }
  sidx_prev_ = sidx_, hs_ready_ = true, ++s.fig.reduced_analyses;
  s.fig.t_analysis += seconds_since(t0);
}

void LinearSolve::apply_preconditioner(const Eigen::VectorXd& rv, Eigen::VectorXd& z) {
  for (int i = 0; i < n_; ++i) {
    const int si = sidx_[i];
    if (si >= 0) {
      rs_[2 * si] = rv[2 * i], rs_[2 * si + 1] = rv[2 * i + 1];
    } else {
      const auto& w = winv_[i];
      z[2 * i] = w[0] * rv[2 * i] + w[1] * rv[2 * i + 1];
      z[2 * i + 1] = w[1] * rv[2 * i] + w[2] * rv[2 * i + 1];
    }
  }
  if (ns_ > 0) {
    strong_->solve(rs_, zs_);
    for (int i = 0; i < n_; ++i)
      if (sidx_[i] >= 0) z[2 * i] = zs_[2 * sidx_[i]], z[2 * i + 1] = zs_[2 * sidx_[i] + 1];
  }
}

bool LinearSolve::reduced_solve(NewtonState& s, const std::vector<double>& hfv, double& delta_last, double cg_tol) {
  const auto t0 = Clock::now();
  auto done = [&](bool ok) {
    s.fig.t_fact += seconds_since(t0);
    if (ok) ++s.fig.reduced_steps;
    else ++s.fig.reduced_fallbacks;
    return ok;
  };
  double* hv = H_.valuePtr();
  const double sigma = load(hv, s, hfv);
  model_.face_coupling(coupling_.data());
  double thr = 0;
  const int ns = ns_ = strong_set(hfv, sigma, thr);
  if (debug_) std::fprintf(stderr, "reduced: %d strong vertices (threshold %.3g sigma)\n", ns, thr);
  if (ns > opt_.reduced_max_fraction * n_) return done(false);
  s.fig.reduced_thr_max = std::max(s.fig.reduced_thr_max, thr);
  analyse_strong(s, ns);

  // The matrix values (loaded above, as in factor()) + delta sigma I: the weak vertices' 2x2 blocks
  // and H_SS positive definite.
  const double delta_min = opt_.regularization;
  double delta = delta_last > 0 ? std::max(delta_min, delta_last / opt_.correction_decay) : delta_min;
  double delta_in = 0, used = -1;
  for (;;) {
    shift_diagonal(model_, hv, (delta - delta_in) * sigma);
    delta_in = delta;
    bool pd = true;
    for (int i = 0; i < n_ && pd; ++i) {
      if (sidx_[i] >= 0) continue;
      const auto& dp = model_.diagonal_positions(i);
      const double a = hv[dp[0]], b = hv[dp[1]], c2 = hv[dp[2]], det = a * c2 - b * b;
      if (!(a > 0 && det > 0)) pd = false;
      winv_[i] = {c2 / det, -b / det, a / det};
    }
    if (pd && ns > 0) {
      double* sv = Hs_.valuePtr();
      for (size_t k = 0; k < hs_map_.size(); ++k) sv[k] = hv[hs_map_[k]];
      ++s.fig.factorizations;
      pd = strong_->factorize(Hs_);
    }
    if (pd) {
      used = delta;
      break;
    }
    if (delta >= opt_.max_correction) break;
    ++s.fig.refactor;
    delta = raised(delta, delta_min, opt_.correction_increase, opt_.max_correction);
  }
  if (used < 0) return done(false);

  // Preconditioned conjugate gradients on H p = -g.
  rs_.resize(2 * ns), zs_.resize(2 * ns);
  const auto Hsym = H_.selfadjointView<Eigen::Lower>();
  Eigen::VectorXd b = -s.g, xk = Eigen::VectorXd::Zero(2 * n_), rk = b, zk(2 * n_), dk, qk(2 * n_);
  apply_preconditioner(rk, zk);
  dk = zk;
  double rz = rk.dot(zk);
  const double bn = b.norm();
  bool conv = bn == 0;
  for (int it = 0; it < opt_.pcg_max_iter && !conv; ++it) {
    qk.noalias() = Hsym * dk;
    const double dq = dk.dot(qk);
    ++s.fig.pcg_iterations;
    if (!(dq > 0)) {
      if (debug_) std::fprintf(stderr, "reduced: negative curvature at CG iteration %d\n", it);
      return done(false);
    }
    const double alpha = rz / dq;
    xk += alpha * dk;
    rk -= alpha * qk;
    if (rk.norm() <= cg_tol * bn) {
      conv = true;
      break;
    }
    apply_preconditioner(rk, zk);
    const double rz2 = rk.dot(zk);
    dk = zk + (rz2 / rz) * dk;
    rz = rz2;
  }
  if (!conv) {
    if (debug_) std::fprintf(stderr, "reduced: CG did not converge, residual %.3e\n", rk.norm() / bn);
    return done(false);
  }
  s.p = xk;
  s.lam2 = -s.g.dot(s.p);
  if (!(std::isfinite(s.lam2) && (s.lam2 > 0 || s.g.squaredNorm() == 0))) return done(false);
  delta_last = used > delta_min ? used : 0;
  s.fig.max_delta = std::max(s.fig.max_delta, used);
  s.fig.reduced_vertices += ns;
  return done(true);
}

void LinearSolve::print_inertia(const NewtonState& s) const {
  SpMat Hd = H_;
  load(Hd.valuePtr(), s, s.hf);
  Eigen::SimplicialLDLT<SpMat, Eigen::Lower, Eigen::AMDOrdering<int>> ld;
  ld.compute(Hd);
  int neg = 0;
  double dmin = 0;
  for (int k = 0; k < ld.vectorD().size(); ++k) neg += ld.vectorD()[k] < 0, dmin = std::min(dmin, ld.vectorD()[k]);
  std::fprintf(stderr, "inertia: %d negative pivots of %d (most negative pivot %.3e)\n", neg, 2 * n_, dmin);
}

}  // namespace sm::newton
