// The morph surface (render.hpp): the merged mesh with one look value per vertex, split at texture
// seams, and its colours baked per vertex for formats that carry colours, not textures.
#include <algorithm>

#include "errors.hpp"
#include "render.hpp"
#include "render_internal.hpp"

namespace sm {

MorphSurface morph_surface(const Faces& F, const Points& pos_a, const Points& pos_b, const SurfaceAttributes& a,
                           const SurfaceAttributes& b, const Points& nrm_a, const Points& nrm_b) {
  render_detail::check_morph_input(F, pos_a, pos_b, "morph_surface");
  const int nv = static_cast<int>(pos_a.rows());
  check_attributes(a, nv, F, "morph_surface (shape A)");
  check_attributes(b, nv, F, "morph_surface (shape B)");
  MorphSurface s;
  for (const Points* n : {&nrm_a, &nrm_b})
    if (n->rows() && (n->rows() != nv || !n->allFinite()))
      throw InputError("morph_surface: normals need one finite row per vertex (" + std::to_string(nv) + ")");
  const Points na = nrm_a.rows() ? nrm_a : vertex_normals(pos_a, F), nb = nrm_b.rows() ? nrm_b : vertex_normals(pos_b, F);
  if (a.empty() && b.empty()) {
    s.F = F, s.pos_a = pos_a, s.pos_b = pos_b;
    if (nrm_a.rows()) s.nrm_a = na;
    if (nrm_b.rows()) s.nrm_b = nb;
    return s;
  }
  // Corner keys: the texture coordinates of both sides; equal keys at one vertex share a split vertex.
  const Eigen::Index nf = F.rows();
  const int cols = (a.has_uv() ? 2 : 0) + (b.has_uv() ? 2 : 0);
  Eigen::MatrixXd keys(cols ? 3 * nf : 0, cols);
  for (Eigen::Index f = 0; f < nf && cols; ++f)
    for (int k = 0; k < 3; ++k) {
      int c = 0;
      for (const SurfaceAttributes* at : {&a, &b})
        if (at->has_uv()) keys.block<1, 2>(3 * f + k, (c++) * 2) = at->uv.row(at->uv_faces(f, k));
    }
  const SplitMesh split = split_vertices(F, nv, keys);
  const Eigen::Index ns = static_cast<Eigen::Index>(split.source.size());
  s.F = split.F;
  s.pos_a.resize(ns, 3), s.pos_b.resize(ns, 3), s.nrm_a.resize(ns, 3), s.nrm_b.resize(ns, 3);
  for (Eigen::Index v = 0; v < ns; ++v) {
    const int o = split.source[static_cast<size_t>(v)];
    s.pos_a.row(v) = pos_a.row(o), s.pos_b.row(v) = pos_b.row(o);
    s.nrm_a.row(v) = na.row(o), s.nrm_b.row(v) = nb.row(o);
  }
  auto side = [&](const SurfaceAttributes& at, Colours& colour, TexCoords& uv, std::shared_ptr<const Image>& texture) {
    if (at.has_colour()) {
      colour.resize(ns, 4);
      for (Eigen::Index v = 0; v < ns; ++v) colour.row(v) = at.colour.row(split.source[static_cast<size_t>(v)]);
    }
    if (at.has_uv()) {
      uv.resize(ns, 2);
      for (Eigen::Index v = 0; v < ns; ++v) {
        const int c = split.corner[static_cast<size_t>(v)];
        uv.row(v) = c < 0 ? Eigen::RowVector2d(0, 0) : Eigen::RowVector2d(at.uv.row(at.uv_faces(c / 3, c % 3)));
      }
      texture = at.texture;
    }
  };
  side(a, s.colour_a, s.uv_a, s.texture_a);
  side(b, s.colour_b, s.uv_b, s.texture_b);
  return s;
}

Colours baked_colours(const MorphSurface& s, bool side_b, const std::array<float, 3>& fallback) {
  const Colours& colour = side_b ? s.colour_b : s.colour_a;
  const TexCoords& uv = side_b ? s.uv_b : s.uv_a;
  const std::shared_ptr<const Image>& texture = side_b ? s.texture_b : s.texture_a;
  const bool textured = uv.rows() > 0 && texture && !texture->empty();
  const Eigen::Index nv = s.pos_a.rows();
  Colours out(nv, 4);
  for (Eigen::Index v = 0; v < nv; ++v) {
    Eigen::Vector4d c(fallback[0], fallback[1], fallback[2], 1.0);
    if (colour.rows()) {
      c = colour.row(v).transpose();
    } else if (textured) {
      c.setOnes();
    }
    if (textured) c = c.cwiseProduct(sample_image(*texture, uv(v, 0), uv(v, 1)));
    out.row(v) = c.transpose();
  }
  return out;
}

}  // namespace sm
