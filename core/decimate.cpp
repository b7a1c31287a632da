// Decimation to a target |V| with OpenMesh's Decimater.
//
// Each step collapses the halfedge (p -> q) of lowest quadric error (Garland-Heckbert: the sum of
// squared distances of q to the planes of the faces around p, ModQuadricT). OpenMesh's
// is_collapse_ok() enforces the link condition, so on a closed 2-manifold every collapse keeps
// the mesh closed, manifold and of the same genus (V-1, E-3, F-2: chi unchanged). Two binary
// guards veto collapses that would make the mesh a poor input for the parameterization: one that
// turns any face normal by more than max_normal_deviation_deg (ModNormalFlippingT: no fold-over)
// and one that creates a face of aspect ratio worse than max_aspect_ratio (ModAspectRatioT: no
// slivers). When the guards block all remaining collapses before the target is reached they are
// relaxed (doubled) and decimation continues, up to a few times; the count is reported.
#include "decimate.hpp"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModAspectRatioT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "errors.hpp"

namespace sm {
namespace {

struct DoubleTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;

OMesh to_openmesh(const TriMesh& m) {
  OMesh om;
  std::vector<OMesh::VertexHandle> vh(m.num_vertices());
  for (int i = 0; i < m.num_vertices(); ++i) vh[i] = om.add_vertex(OMesh::Point(m.V(i, 0), m.V(i, 1), m.V(i, 2)));
  for (int f = 0; f < m.num_faces(); ++f) {
    const auto fh = om.add_face(vh[m.F(f, 0)], vh[m.F(f, 1)], vh[m.F(f, 2)]);
    if (!fh.is_valid()) throw InputError("decimate: face " + std::to_string(f) + " cannot be added (not manifold)");
  }
  return om;
}

TriMesh from_openmesh(const OMesh& om) {
  TriMesh m;
  m.V.resize(static_cast<Eigen::Index>(om.n_vertices()), 3);
  m.F.resize(static_cast<Eigen::Index>(om.n_faces()), 3);
  for (const auto v : om.vertices()) {
    const auto& p = om.point(v);
    m.V.row(v.idx()) << p[0], p[1], p[2];
  }
  for (const auto f : om.faces()) {
    int k = 0;
    for (const auto v : om.fv_ccw_range(f)) m.F(f.idx(), k++) = v.idx();
  }
  return m;
}

}  // namespace

namespace {

// Records every collapse the Decimater performs, in the input's vertex indices (a vertex
// property: OpenMesh re-indexes at garbage collection between relaxation rounds).
template <class MeshT>
class ModRecordT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModRecordT, MeshT, Record);
  explicit ModRecordT(MeshT& mesh) : Base(mesh, true) {}
  void set_output(OpenMesh::VPropHandleT<int> original, std::vector<Collapse>* out) {
    original_ = original;
    out_ = out;
  }
  void preprocess_collapse(const CollapseInfo& ci) override {
    if (out_) out_->push_back({Base::mesh().property(original_, ci.v0), Base::mesh().property(original_, ci.v1)});
  }

 private:
  OpenMesh::VPropHandleT<int> original_;
  std::vector<Collapse>* out_ = nullptr;
};

// Decimates om in place to about target vertices (quadric priority, flip and aspect guards,
// relaxed when they block); om is garbage-collected at the end. Returns the collapse count.
int run_decimater(OMesh& om, int target, int tolerance, const DecimateOptions& options, int* relaxations,
                  std::vector<Collapse>* record) {
  om.request_vertex_status();
  om.request_edge_status();
  om.request_face_status();
  om.request_face_normals();
  om.update_face_normals();
  OpenMesh::VPropHandleT<int> original;
  om.add_property(original);
  for (const auto v : om.vertices()) om.property(original, v) = v.idx();

  using Decimater = OpenMesh::Decimater::DecimaterT<OMesh>;
  int collapses = 0;
  double max_dev = options.max_normal_deviation_deg, max_aspect = options.max_aspect_ratio;
  for (int attempt = 0; attempt < 6; ++attempt) {
    Decimater dec(om);
    OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
    OpenMesh::Decimater::ModNormalFlippingT<OMesh>::Handle flip;
    OpenMesh::Decimater::ModAspectRatioT<OMesh>::Handle aspect;
    ModRecordT<OMesh>::Handle rec;
    dec.add(quadric);
    dec.module(quadric).unset_max_err();  // the target count, not an error bound, stops it
    dec.add(flip);
    dec.add(aspect);
    dec.add(rec);
    dec.module(flip).set_max_normal_deviation(max_dev);
    dec.module(aspect).set_aspect_ratio(static_cast<float>(max_aspect));
    dec.module(aspect).set_binary(true);
    dec.module(rec).set_output(original, record);
    if (!dec.initialize()) throw InputError("decimate: OpenMesh's Decimater could not be initialised");
    collapses += static_cast<int>(dec.decimate_to(static_cast<size_t>(target)));
    om.garbage_collection();
    if (static_cast<int>(om.n_vertices()) <= target + tolerance) break;
    // Blocked by the guards: relax them and go on from where it stopped.
    if (relaxations) ++*relaxations;
    max_dev = std::min(170.0, 1.5 * max_dev);
    max_aspect *= 2.0;
  }
  om.remove_property(original);
  return collapses;
}

void check_decimation_input(const TriMesh& mesh, int target) {
  const TopologyReport in = analyse_topology(mesh);
  if (!in.accepted || in.genus != 0)
    throw InputError("decimate: the input is not a closed, manifold, genus-0 mesh");
  if (target < 4 || target > mesh.num_vertices())
    throw InputError("decimate: target_vertices " + std::to_string(target) + " is outside 4.." +
                     std::to_string(mesh.num_vertices()));
}

}  // namespace

std::vector<Collapse> collapse_sequence(const TriMesh& mesh, const DecimateOptions& options, int* guard_relaxations) {
  check_decimation_input(mesh, options.target_vertices);
  OMesh om = to_openmesh(mesh);
  std::vector<Collapse> record;
  record.reserve(static_cast<size_t>(mesh.num_vertices() - options.target_vertices));
  int relaxations = 0;
  run_decimater(om, options.target_vertices, 0, options, &relaxations, &record);
  if (guard_relaxations) *guard_relaxations = relaxations;
  return record;
}

DecimateResult decimate_to_vertices(const TriMesh& mesh, const DecimateOptions& options) {
  const int target = options.target_vertices;
  check_decimation_input(mesh, target);
  OMesh om = to_openmesh(mesh);
  DecimateResult res;
  const int tol = static_cast<int>(std::floor(options.tolerance_fraction * target));
  res.collapses = run_decimater(om, target, tol, options, &res.guard_relaxations, nullptr);

  res.mesh = from_openmesh(om);
  res.topology = analyse_topology(res.mesh);
  const int got = res.mesh.num_vertices();
  if (std::abs(got - target) > tol)
    throw InputError("decimate: reached " + std::to_string(got) + " vertices, not within " +
                     std::to_string(tol) + " of the target " + std::to_string(target));
  if (!res.topology.accepted || res.topology.genus != 0)
    throw InputError("decimate: the decimated mesh is not closed, manifold and genus 0");
  orient_outward(res.mesh);
  res.topology = analyse_topology(res.mesh);
  return res;
}

TriMesh loop_subdivide(const TriMesh& mesh, int times) {
  if (times < 0 || times > 5) throw InputError("loop_subdivide: times must be in 0..5, got " + std::to_string(times));
  const TopologyReport topo = analyse_topology(mesh);
  if (!topo.accepted) throw InputError("loop_subdivide: the input is not closed, manifold, connected and genus 0");
  if (times == 0) return mesh;
  OMesh om = to_openmesh(mesh);
  OpenMesh::Subdivider::Uniform::LoopT<OMesh> loop;
  loop.attach(om);
  loop(static_cast<size_t>(times));
  loop.detach();
  om.garbage_collection();
  return from_openmesh(om);
}

}  // namespace sm
