#pragma once
// Helpers shared by the initial maps of starts/ (laplace, tutte, barycentric, unfold_locally): the
// input checks, a cheap floating-point validity test, the connectivity of a closed mesh, uniform-weight
// Dirichlet Laplacians and their solve, vertex areas, arc-length positions on a chain, and the
// finishing of a result. Internal to starts/ (included only by starts/*.cpp); see init_maps.hpp for
// the public contract.
#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "init_maps.hpp"

namespace sm::start_internal {

using Clock = std::chrono::steady_clock;
using Vec3 = Eigen::Vector3d;
constexpr double kPi = 3.14159265358979323846;

std::string fmt(double v, int prec = 3);

/// Throws std::invalid_argument (prefixed by who) unless target has one row per vertex and the
/// faces are non-empty with indices in [0, #V).
void check_inputs(const TriMesh& mesh, const Points& target, const char* who);

inline Vec3 row(const Points& X, int i) { return Vec3(X(i, 0), X(i, 1), X(i, 2)); }

// ---------------------------------------------------------------------------------------------
// Cheap floating-point validity test: folds (det <= 0), min det, and the cover (sum of signed
// spherical areas / 4 pi, Van Oosterom-Strackee, for unit points), computed only when unfolded.
struct FastCheck {
  int folds = 0;
  double min_det = std::numeric_limits<double>::infinity();
  double cover = 0;
  bool finite = true;
  bool valid() const { return finite && folds == 0 && std::abs(cover - 1.0) < 1e-6; }
};

double cover_of(const Faces& F, const Points& X);
FastCheck fast_check(const Faces& F, const Points& X);

// ---------------------------------------------------------------------------------------------
// Connectivity of a closed, manifold, consistently ccw-oriented mesh. Around each vertex v the
// entry k in [ptr[v], ptr[v+1]) holds a face fc[k] of v and the neighbour nbr[k] such that the
// halfedge v -> nbr[k] belongs to fc[k]; in a closed manifold mesh every neighbour occurs once.
struct Conn {
  const Faces& F;
  int n;
  std::vector<int> ptr, fc, nbr;

  Conn(const Faces& F_, int n_) : F(F_), n(n_) {
    VertexFaces vf = vertex_faces(F_, n_);
    ptr = std::move(vf.ptr);
    fc = std::move(vf.idx);
    nbr.resize(fc.size());
    for (int v = 0; v < n; ++v)
      for (int k = ptr[v]; k < ptr[v + 1]; ++k) nbr[k] = next_of(fc[k], v);
  }
  int degree(int v) const { return ptr[v + 1] - ptr[v]; }
  int corner(int f, int v) const { return F(f, 0) == v ? 0 : (F(f, 1) == v ? 1 : 2); }
  int next_of(int f, int v) const { return F(f, (corner(f, v) + 1) % 3); }  // f = (v, x, y): x
  int prev_of(int f, int v) const { return F(f, (corner(f, v) + 2) % 3); }  // f = (v, x, y): y
  int face_with_halfedge(int v, int w) const {  // the face containing v -> w, or -1
    for (int k = ptr[v]; k < ptr[v + 1]; ++k)
      if (nbr[k] == w) return fc[k];
    return -1;
  }
  bool adjacent(int a, int b) const { return face_with_halfedge(a, b) >= 0; }
  // The face after f counter-clockwise (seen from outside) around v: (v, x, y) -> (v, y, z).
  int next_face_ccw(int f, int v) const { return face_with_halfedge(v, prev_of(f, v)); }
  // The link of v, counter-clockwise seen from outside (for each face (v, a, b): a -> b).
  std::vector<int> link_chain(int v) const {
    std::vector<int> chain;
    const int f0 = fc[ptr[v]];
    int f = f0;
    for (int it = 0; it < degree(v); ++it) {
      chain.push_back(next_of(f, v));
      f = next_face_ccw(f, v);
      if (f == f0 || f < 0) break;
    }
    return chain;
  }
  // BFS distances from the sources, not entering excluded vertices; -1 = unreached.
  std::vector<int> bfs(const std::vector<int>& sources, const std::vector<char>* excluded = nullptr) const {
    std::vector<int> d(n, -1), q;
    q.reserve(n);
    for (int s : sources)
      if (d[s] < 0) d[s] = 0, q.push_back(s);
    for (size_t h = 0; h < q.size(); ++h) {
      const int v = q[h];
      for (int k = ptr[v]; k < ptr[v + 1]; ++k) {
        const int w = nbr[k];
        if (d[w] >= 0 || (excluded && (*excluded)[w])) continue;
        d[w] = d[v] + 1;
        q.push_back(w);
      }
    }
    return d;
  }
};

// Uniform-weight Dirichlet graph Laplacian on the unknowns (index[v] >= 0, numbered 0..count-1):
// row i holds the number of neighbours of i not marked in `ignore` on the diagonal and -1 for each
// unknown neighbour. Symmetric positive definite when every component touches a fixed vertex.
Eigen::SparseMatrix<double> dirichlet_laplacian(const Conn& C, const std::vector<int>& index, int count,
                                                const std::vector<char>* ignore);

// Solves A X = B (A symmetric positive definite) by sparse LDL^T.
bool solve_spd(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& X);

// Per-vertex area weights: one third of the 3D areas of the faces around each vertex.
Eigen::VectorXd vertex_areas(const TriMesh& mesh);

// Rotates X onto the target, certifies it and stores it in res. If the rotation broke the
// validity of a map that was valid before (possible only for faces with det at rounding level),
// keeps the unrotated map and says so.
void finish_rotated(InitResult& res, const Faces& F, Points X, const Points& target);

/// Appends the certificate's failure counts to res.message.
void describe_invalid(InitResult& res);

/// A failed result of method m: the central projection about the surface centroid, its
/// certificate, message why and the time since t0.
InitResult failed_result(const TriMesh& mesh, InitMethod m, const std::string& why, Clock::time_point t0);

// Positions on a closed chain by 3D arc length, as fractions in [0, 1) starting at chain[s0];
// uniform spacing when some edge has zero or non-finite length.
std::vector<double> arc_fractions(const Points& V, const std::vector<int>& chain, int s0);

}  // namespace sm::start_internal
