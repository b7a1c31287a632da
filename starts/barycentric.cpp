// barycentric start (after Brechbuhler et al., paper Section 3.2), built to be valid. Contract in
// init_maps.hpp.
#include "init_maps.hpp"

#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "problem.hpp"  // det3
#include "start_internal.hpp"
#include "timing.hpp"

namespace sm {

using namespace start_internal;

// barycentric (after Brechbuhler et al.), a variant built to be valid:
//  * poles N, S: the pair at maximal Euclidean distance that is not adjacent (exact O(n^2) for
//    n <= 4000, else double sweeps: farthest from a vertex, farthest from that, ...). If the two
//    are closer than 3 in the graph, S becomes the farthest vertex at graph distance >= 3 from N,
//    so that link(N) and link(S) are disjoint.
//  * removing N and S leaves an annulus bounded by link(N) and link(S). u: uniform-weight
//    harmonic, 0 on link(N), 1 on link(S). phi: uniform-weight harmonic with a 2 pi jump across a
//    BFS shortest vertex path (date line) from link(N) to link(S); on the links phi is spread by
//    3D arc length, increasing ccw around N and clockwise around S (seen from outside). One
//    matrix and one LDL^T factorisation for both: (phi, u) is a Tutte embedding of the annulus in
//    a cylinder.
//  * latitude, two candidates from the same (u, phi), the one valid in floating point with the
//    larger min det is kept:
//    - Mercator: the cylinder (phi, s = H u), H = sqrt(E_phi / E_u) (its conformal height from
//      the two Dirichlet energies; capped at kMaxHeight), to the sphere by the inverse Mercator
//      map cos theta = -tanh(s - sigma), sin theta = 1 / cosh(s - sigma), sigma by a safeguarded
//      Newton iteration so that the area-weighted mean of z is 0. Near-conformal, so the rings
//      around the poles stay well shaped, but the pole caps shrink like e^(-H/2) on long meshes;
//    - linear (Brechbuhler's): theta = th0 + (pi - 2 th0) u, th0 = pi / graph distance of the
//      poles (about one ring). Less clustered on elongated meshes, but its thin fans around the
//      poles can fold as chord triangles (it folds on fox-313 and knight-502 of the shared set).
//    Poles at (0, 0, +-1).
//  * graphs without a pair at distance >= 3 (tiny meshes such as the octahedron): plain
//    Brechbuhler, theta = pi u with u harmonic on the whole mesh, u(N) = 0, u(S) = 1; phi fixed on
//    link(N) only. The tetrahedron (every pair adjacent) gets the tutte map.
//  * rotate_onto(target), exact certificate. `iterations` = 0 (direct solves).
namespace {

std::pair<int, int> diameter_pair(const Points& V, const Conn& C) {
  const int n = static_cast<int>(V.rows());
  int bi = 0, bj = 0;
  double best = -1;
  if (n <= 4000) {
    for (int i = 0; i < n; ++i) {
      const double xi = V(i, 0), yi = V(i, 1), zi = V(i, 2);
      for (int j = i + 1; j < n; ++j) {
        const double dx = V(j, 0) - xi, dy = V(j, 1) - yi, dz = V(j, 2) - zi;
        const double d = dx * dx + dy * dy + dz * dz;
        if (d > best && !C.adjacent(i, j)) best = d, bi = i, bj = j;
      }
    }
    return {bi, bj};
  }
  auto farthest = [&](int from, double& dist) {
    int arg = -1;
    dist = -1;
    for (int j = 0; j < n; ++j) {
      if (j == from) continue;
      const double d = (row(V, from) - row(V, j)).squaredNorm();
      if (d > dist && !C.adjacent(from, j)) dist = d, arg = j;
    }
    return arg;
  };
  int a = 0;
  for (int sweep = 0; sweep < 8; ++sweep) {
    double d;
    const int b = farthest(a, d);
    if (b < 0 || !(d > best)) break;
    best = d, bi = a, bj = b, a = b;
  }
  return {bi, bj};
}

}  // namespace

InitResult barycentric_init(const TriMesh& mesh, const Points& target, const InitOptions& options) {
  const auto t0 = Clock::now();
  check_inputs(mesh, target, "barycentric_init");
  constexpr double kMaxHeight = 24.0;     // cylinder height cap: pole caps >= ~1e-5 rad
  constexpr double kMinPoleAngle = 1e-6;  // bound of the balancing shift
  const Faces& F = mesh.F;
  const int n = mesh.num_vertices();
  const int nf = mesh.num_faces();
  InitResult res;
  res.method = InitMethod::Barycentric;
  const Conn C(F, n);

  auto [N, S] = diameter_pair(mesh.V, C);
  if (N == S || C.adjacent(N, S)) {  // tetrahedron: every pair adjacent
    InitResult t = tutte_init(mesh, target, options);
    t.method = InitMethod::Barycentric;
    t.message = "barycentric: no non-adjacent vertex pair; used the tutte construction: " + t.message;
    t.time_s = seconds_since(t0);
    return t;
  }
  const std::vector<int> dN = C.bfs({N});
  if (dN[S] < 3) {
    int cand = -1;
    double bd = -1;
    for (int v = 0; v < n; ++v)
      if (dN[v] >= 3) {
        const double d = (row(mesh.V, v) - row(mesh.V, N)).squaredNorm();
        if (d > bd) bd = d, cand = v;
      }
    if (cand >= 0) S = cand;
  }
  const bool annulus = dN[S] >= 3;
  const std::vector<int> linkN = C.link_chain(N), linkS = C.link_chain(S);
  std::vector<char> inN(n, 0), inS(n, 0), pole(n, 0);
  for (int v : linkN) inN[v] = 1;
  for (int v : linkS) inS[v] = 1;
  pole[N] = pole[S] = 1;

  // --- date line p_0 .. p_m: p_0 in link(N), p_m in link(S) (annulus: BFS shortest path, which
  // has no chords); otherwise a single vertex of link(N) adjacent to S.
  std::vector<int> path;
  if (annulus) {
    std::vector<int> par(n, -1), q;
    std::vector<char> seen(pole);
    for (int v : linkN) seen[v] = 1, q.push_back(v);
    int hit = -1;
    for (size_t h = 0; h < q.size() && hit < 0; ++h) {
      const int v = q[h];
      for (int k = C.ptr[v]; k < C.ptr[v + 1] && hit < 0; ++k) {
        const int w = C.nbr[k];
        if (seen[w]) continue;
        seen[w] = 1, par[w] = v, q.push_back(w);
        if (inS[w]) hit = w;
      }
    }
    for (int v = hit; v >= 0; v = par[v]) path.push_back(v);
    std::reverse(path.begin(), path.end());
  } else {
    for (int v : linkN)
      if (inS[v]) {
        path.push_back(v);
        break;
      }
  }
  if (path.empty())
    return failed_result(mesh, InitMethod::Barycentric, "barycentric: no date line between the poles", t0);
  const int m = static_cast<int>(path.size()) - 1;
  std::vector<char> onpath(n, 0);
  for (int v : path) onpath[v] = 1;

  // --- sides of the date line: right[3 f + k] = 1 for the corner k of a path vertex in a face f
  // on the right of the path (walking from N to S, seen from outside). Around p_k, the faces ccw
  // from the halfedge p_k -> p_{k+1} up to the one with p_{k-1} -> p_k are on the left
  // (p_{-1} = N, p_{m+1} = S).
  std::vector<std::uint8_t> right(3 * static_cast<size_t>(nf), 0);
  for (int k = 0; k <= m; ++k) {
    const int v = path[k];
    const int back = k > 0 ? path[k - 1] : N;
    const int fwd = k < m ? path[k + 1] : S;
    const int g0 = C.face_with_halfedge(v, fwd);
    int g = g0;
    bool left = true;
    for (int it = 0; it < C.degree(v) && g >= 0; ++it) {
      if (!left) right[3 * g + C.corner(g, v)] = 1;
      if (left && C.prev_of(g, v) == back) left = false;
      g = C.next_face_ccw(g, v);
      if (g == g0) break;
    }
  }
  // jump of the lifted phi along the halfedge v -> w: (phi_w + 2 pi jump) - phi_v is continuous.
  auto jump = [&](int v, int w) -> int {
    if (!onpath[v] && !onpath[w]) return 0;
    const int f = C.face_with_halfedge(v, w);
    return int(right[3 * f + C.corner(f, w)]) - int(right[3 * f + C.corner(f, v)]);
  };

  // --- fixed values.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> phi(n, nan), u(n, nan);
  {
    const int sN = static_cast<int>(std::find(linkN.begin(), linkN.end(), path.front()) - linkN.begin());
    const std::vector<double> fN = arc_fractions(mesh.V, linkN, sN);
    for (size_t k = 0; k < linkN.size(); ++k) phi[linkN[(sN + k) % linkN.size()]] = 2 * kPi * fN[k];
    if (annulus) {
      const int sS = static_cast<int>(std::find(linkS.begin(), linkS.end(), path.back()) - linkS.begin());
      const std::vector<double> fS = arc_fractions(mesh.V, linkS, sS);
      for (size_t k = 0; k < linkS.size(); ++k) phi[linkS[(sS + k) % linkS.size()]] = k == 0 ? 0.0 : 2 * kPi * (1 - fS[k]);
      for (int v : linkN) u[v] = 0.0;
      for (int v : linkS) u[v] = 1.0;
    } else {
      u[N] = 0.0, u[S] = 1.0;
    }
  }
  // --- unknowns and solves.
  std::vector<int> pidx(n, -1), uidx(n, -1);
  int np = 0, nu = 0;
  for (int v = 0; v < n; ++v) {
    if (pole[v]) continue;
    if (!inN[v] && !(annulus && inS[v])) pidx[v] = np++;
    if (!annulus) uidx[v] = nu++;
  }
  auto fill_rhs = [&](const std::vector<int>& index, bool with_phi, const std::vector<double>& uval, int ucol,
                      Eigen::MatrixXd& B) {
    for (int v = 0; v < n; ++v) {
      const int i = index[v];
      if (i < 0) continue;
      for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k) {
        const int w = C.nbr[k];
        if (with_phi && !pole[w]) B(i, 0) += (index[w] < 0 ? phi[w] : 0.0) + 2 * kPi * jump(v, w);
        if (ucol >= 0 && index[w] < 0) B(i, ucol) += uval[w];
      }
    }
  };
  if (annulus) {  // no unknown is adjacent to a pole: one matrix, columns phi and u
    const Eigen::SparseMatrix<double> A = dirichlet_laplacian(C, pidx, np, nullptr);
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(np, 2), X2;
    fill_rhs(pidx, true, u, 1, B);
    if (!solve_spd(A, B, X2)) return failed_result(mesh, InitMethod::Barycentric, "barycentric: the sparse solve failed", t0);
    for (int v = 0; v < n; ++v)
      if (pidx[v] >= 0) phi[v] = X2(pidx[v], 0), u[v] = X2(pidx[v], 1);
  } else {
    const Eigen::SparseMatrix<double> Ap = dirichlet_laplacian(C, pidx, np, &pole);
    const Eigen::SparseMatrix<double> Au = dirichlet_laplacian(C, uidx, nu, nullptr);
    Eigen::MatrixXd Bp = Eigen::MatrixXd::Zero(np, 1), Bu = Eigen::MatrixXd::Zero(nu, 1), Xp, Xu;
    fill_rhs(pidx, true, u, -1, Bp);
    fill_rhs(uidx, false, u, 0, Bu);
    if (!solve_spd(Ap, Bp, Xp) || !solve_spd(Au, Bu, Xu))
      return failed_result(mesh, InitMethod::Barycentric, "barycentric: the sparse solve failed", t0);
    for (int v = 0; v < n; ++v) {
      if (pidx[v] >= 0) phi[v] = Xp(pidx[v], 0);
      if (uidx[v] >= 0) u[v] = Xu(uidx[v], 0);
    }
  }

  // --- to the sphere.
  const Eigen::VectorXd va = vertex_areas(mesh);
  Points X(n, 3);
  std::ostringstream msg;
  msg << "barycentric: poles " << N << ", " << S << " (graph distance " << dN[S] << "), date line of " << path.size()
      << " vertices";
  if (annulus) {
    double Eu = 0, Ep = 0;  // Dirichlet energies over the annulus edges (each once)
    for (int v = 0; v < n; ++v) {
      if (pole[v]) continue;
      for (int k = C.ptr[v]; k < C.ptr[v + 1]; ++k) {
        const int w = C.nbr[k];
        if (w < v || pole[w]) continue;
        const double du = u[w] - u[v], dp = phi[w] + 2 * kPi * jump(v, w) - phi[v];
        Eu += du * du, Ep += dp * dp;
      }
    }
    double H = std::sqrt(Ep / Eu);
    if (!std::isfinite(H) || !(H > 0)) H = 2 * kPi;
    const double Heff = std::min(H, kMaxHeight);
    // Balance: G(sigma) = sum_i A_i tanh(s_i - sigma) (= -sum A_i z_i) = 0, decreasing in sigma,
    // for sigma in [Heff - L, L] (both pole caps at least kMinPoleAngle).
    const double L = -std::log(std::tan(kMinPoleAngle / 2));
    double lo = std::min(Heff - L, Heff / 2), hi = std::max(L, Heff / 2);
    auto G = [&](double sigma, double* dG) {
      double g = va[S] - va[N], dg = 0;
      for (int v = 0; v < n; ++v) {
        if (pole[v]) continue;
        const double t = std::tanh(Heff * u[v] - sigma);
        g += va[v] * t, dg -= va[v] * (1 - t * t);
      }
      if (dG) *dG = dg;
      return g;
    };
    double sigma = Heff / 2;
    for (int it = 0; it < 50; ++it) {
      double dg;
      const double g = G(sigma, &dg);
      if (std::abs(g) < 1e-12 * va.sum()) break;
      (g > 0 ? lo : hi) = sigma;
      double next = dg < 0 ? sigma - g / dg : 0.5 * (lo + hi);
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      if (std::abs(next - sigma) < 1e-12) break;
      sigma = next;
    }
    for (int v = 0; v < n; ++v) {
      if (v == N) X.row(v) << 0, 0, 1;
      else if (v == S) X.row(v) << 0, 0, -1;
      else {
        const double x = Heff * u[v] - sigma;
        const double st = 1.0 / std::cosh(x), ct = -std::tanh(x);
        X.row(v) << st * std::cos(phi[v]), st * std::sin(phi[v]), ct;
      }
    }
    msg << "; cylinder height " << fmt(H) << (H > Heff ? " (capped at " + fmt(Heff) + ")" : "") << ", pole caps "
        << fmt(2 * std::atan(std::exp(-sigma))) << ", " << fmt(2 * std::atan(std::exp(-(Heff - sigma)))) << " rad";
    // The linear latitude theta = th0 + (pi - 2 th0) u (th0 = pi / graph distance of the poles,
    // about one ring) as the alternative: kept instead when it is valid and has the larger min det
    // (it clusters less on elongated meshes, where the Mercator caps become exponentially small).
    const FastCheck cm = fast_check(F, X);
    Points XL(n, 3);
    const double th0 = kPi / dN[S];
    for (int v = 0; v < n; ++v) {
      if (v == N) XL.row(v) << 0, 0, 1;
      else if (v == S) XL.row(v) << 0, 0, -1;
      else {
        const double th = th0 + (kPi - 2 * th0) * u[v];
        XL.row(v) << std::sin(th) * std::cos(phi[v]), std::sin(th) * std::sin(phi[v]), std::cos(th);
      }
    }
    const FastCheck cl = fast_check(F, XL);
    const bool linear = cl.valid() && (!cm.valid() || cl.min_det > cm.min_det);
    if (linear) X.swap(XL);
    msg << "; latitude " << (linear ? "linear" : "Mercator") << " (min det: Mercator " << cm.min_det
        << (cm.valid() ? "" : " [folded]") << ", linear " << cl.min_det << (cl.valid() ? "" : " [folded]") << ")";
  } else {
    for (int v = 0; v < n; ++v) {
      if (v == N) X.row(v) << 0, 0, 1;
      else if (v == S) X.row(v) << 0, 0, -1;
      else {
        const double th = kPi * u[v];
        X.row(v) << std::sin(th) * std::cos(phi[v]), std::sin(th) * std::sin(phi[v]), std::cos(th);
      }
    }
    msg << "; plain Brechbuhler latitude (no pole pair at graph distance >= 3)";
  }
  const FastCheck chk = fast_check(F, X);
  msg << "; min det " << chk.min_det << ", folds " << chk.folds;
  res.message = msg.str();
  res.iterations = 0;
  finish_rotated(res, F, X, target);
  res.success = res.certificate.valid;
  if (!res.success) describe_invalid(res);
  res.time_s = seconds_since(t0);
  return res;
}

}  // namespace sm
