// glTF 2.0 binary (.glb) of the morph: one mesh, one triangle primitive whose base attributes are
// shape A and whose single morph target holds the displacements to shape B.
//
// A glTF viewer evaluates  POSITION(w) = POSITION + w * target.POSITION  (same for NORMAL, then
// renormalised by the viewer), so with target.POSITION = B - A the weight w plays the role of the
// renderer's t: w = 0 shows A, w = 1 shows B. The displacements are taken in double and rounded
// once to float, so A + (B - A) reproduces B to float precision. The spec requires min/max on
// every POSITION accessor (base and target) and on animation inputs; they are computed from the
// stored float values so they match the data exactly.
//
// Layout of the single buffer (every view 4-byte aligned, tightly packed):
//   [A positions][A normals][B - A positions][nB - nA normals]([A colours][B - A colours][A uv][B uv])
//   [indices uint32][anim times][anim weights]
// With a look (MorphSurface), COLOR_0 is the baked colour of A and the target's COLOR_0 the change
// to B's: glTF 2.0 lets clients morph COLOR_n (three.js does); ones that do not show A's colours.
#include <tiny_gltf.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>

#include "atomic_file.hpp"
#include "errors.hpp"
#include "render.hpp"
#include "render_internal.hpp"

namespace sm {
namespace {

// Appends raw bytes as a new buffer view and returns its index.
int add_view(tinygltf::Model& m, const void* data, size_t bytes, int target) {
  auto& buf = m.buffers[0].data;
  while (buf.size() % 4) buf.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buf.size();
  view.byteLength = bytes;
  view.target = target;  // 0: no target (animation data)
  const auto* p = static_cast<const unsigned char*>(data);
  buf.insert(buf.end(), p, p + bytes);
  m.bufferViews.push_back(view);
  return static_cast<int>(m.bufferViews.size()) - 1;
}

using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

int add_vec3(tinygltf::Model& m, const FloatRows& values, bool with_bounds) {
  tinygltf::Accessor acc;
  acc.bufferView = add_view(m, values.data(), static_cast<size_t>(values.size()) * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
  acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  acc.type = TINYGLTF_TYPE_VEC3;
  acc.count = static_cast<size_t>(values.rows());
  if (with_bounds) {
    for (int j = 0; j < 3; ++j) {
      acc.minValues.push_back(values.col(j).minCoeff());
      acc.maxValues.push_back(values.col(j).maxCoeff());
    }
  }
  m.accessors.push_back(acc);
  return static_cast<int>(m.accessors.size()) - 1;
}

// Float rows (2 or 4 columns) as a VEC2 / VEC4 accessor.
int add_rows(tinygltf::Model& m, const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& values, int type,
             bool with_bounds) {
  tinygltf::Accessor acc;
  acc.bufferView = add_view(m, values.data(), static_cast<size_t>(values.size()) * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
  acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  acc.type = type;
  acc.count = static_cast<size_t>(values.rows());
  if (with_bounds)
    for (Eigen::Index j = 0; j < values.cols(); ++j) {
      acc.minValues.push_back(values.col(j).minCoeff());
      acc.maxValues.push_back(values.col(j).maxCoeff());
    }
  m.accessors.push_back(acc);
  return static_cast<int>(m.accessors.size()) - 1;
}

int add_scalars(tinygltf::Model& m, const std::vector<float>& values, bool with_bounds) {
  tinygltf::Accessor acc;
  acc.bufferView = add_view(m, values.data(), values.size() * sizeof(float), 0);
  acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  acc.type = TINYGLTF_TYPE_SCALAR;
  acc.count = values.size();
  if (with_bounds) {
    acc.minValues = {*std::min_element(values.begin(), values.end())};
    acc.maxValues = {*std::max_element(values.begin(), values.end())};
  }
  m.accessors.push_back(acc);
  return static_cast<int>(m.accessors.size()) - 1;
}

}  // namespace

std::string morph_glb(const Faces& F, const Points& pos_a, const Points& pos_b, const std::string& name,
                      const std::string& target_name) {
  render_detail::check_morph_input(F, pos_a, pos_b, "morph_glb");
  MorphSurface surface;
  surface.F = F, surface.pos_a = pos_a, surface.pos_b = pos_b;
  return morph_glb(surface, name, target_name);
}

std::string morph_glb(const MorphSurface& surface, const std::string& name, const std::string& target_name) {
  const Faces& F = surface.F;
  const Points &pos_a = surface.pos_a, &pos_b = surface.pos_b;
  render_detail::check_surface(surface, "morph_glb");
  const Points na = surface.nrm_a.rows() ? surface.nrm_a : vertex_normals(pos_a, F);
  const Points nb = surface.nrm_b.rows() ? surface.nrm_b : vertex_normals(pos_b, F);
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "spheremorph";
  m.buffers.resize(1);

  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = add_vec3(m, pos_a.cast<float>(), true);
  prim.attributes["NORMAL"] = add_vec3(m, na.cast<float>(), false);
  std::map<std::string, int> target;
  target["POSITION"] = add_vec3(m, (pos_b - pos_a).cast<float>(), true);
  target["NORMAL"] = add_vec3(m, (nb - na).cast<float>(), false);
  const bool look = surface.has_look();
  const RenderOptions defaults;
  if (look) {  // the look baked per vertex; the morph target's colour moves it with the shape
    const Colours ca = baked_colours(surface, false, defaults.colour), cb = baked_colours(surface, true, defaults.colour);
    prim.attributes["COLOR_0"] = add_rows(m, ca.cast<float>(), TINYGLTF_TYPE_VEC4, false);
    target["COLOR_0"] = add_rows(m, (cb - ca).cast<float>(), TINYGLTF_TYPE_VEC4, false);
    int set = 0;
    for (const TexCoords* uv : {&surface.uv_a, &surface.uv_b}) {
      if (uv->rows() == 0) continue;
      TexCoords flipped = *uv;  // glTF's texture coordinates have v down
      flipped.col(1) = (1.0 - uv->col(1).array()).matrix();
      prim.attributes["TEXCOORD_" + std::to_string(set++)] = add_rows(m, flipped.cast<float>(), TINYGLTF_TYPE_VEC2, false);
    }
  }
  prim.targets.push_back(target);

  static_assert(sizeof(int) == sizeof(uint32_t), "faces are stored as they are");
  tinygltf::Accessor idx;
  idx.bufferView = add_view(m, F.data(), static_cast<size_t>(F.size()) * sizeof(int), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  idx.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  idx.type = TINYGLTF_TYPE_SCALAR;
  idx.count = static_cast<size_t>(F.size());
  m.accessors.push_back(idx);
  prim.indices = static_cast<int>(m.accessors.size()) - 1;

  // Double-sided like the renderer: the merged mesh's orientation is consistent but not known to be outward.
  tinygltf::Material mat;
  mat.name = name;
  if (look)
    mat.pbrMetallicRoughness.baseColorFactor = {1.0, 1.0, 1.0, 1.0};  // COLOR_0 is the colour
  else
    mat.pbrMetallicRoughness.baseColorFactor = {defaults.colour[0], defaults.colour[1], defaults.colour[2], 1.0};
  mat.pbrMetallicRoughness.metallicFactor = 0.0;
  mat.pbrMetallicRoughness.roughnessFactor = 0.6;
  mat.doubleSided = true;
  m.materials.push_back(mat);
  prim.material = 0;

  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(prim);
  mesh.weights = {0.0};
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(target_name)});
  mesh.extras = tinygltf::Value(extras);
  m.meshes.push_back(mesh);

  tinygltf::Node node;
  node.name = name;
  node.mesh = 0;
  m.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.name = name;
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  // A -> B -> A over 4 s, so a looping viewer plays the morph without a jump.
  tinygltf::AnimationSampler sampler;
  sampler.input = add_scalars(m, {0.0f, 2.0f, 4.0f}, true);
  sampler.output = add_scalars(m, {0.0f, 1.0f, 0.0f}, false);
  sampler.interpolation = "LINEAR";
  tinygltf::AnimationChannel channel;
  channel.sampler = 0;
  channel.target_node = 0;
  channel.target_path = "weights";
  tinygltf::Animation anim;
  anim.name = name;
  anim.samplers.push_back(sampler);
  anim.channels.push_back(channel);
  m.animations.push_back(anim);

  std::ostringstream glb;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, glb, false, true)) throw std::runtime_error("glTF serialisation failed");
  return glb.str();
}

void write_morph_glb(const std::string& path, const MorphSurface& surface) {
  render_detail::check_surface(surface, "write_morph_glb");
  namespace fs = std::filesystem;
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IOError(path + ": directory " + dir.string() + " does not exist");
  write_text_file(path, morph_glb(surface));
}

void write_morph_glb(const std::string& path, const Faces& F, const Points& pos_a, const Points& pos_b) {
  render_detail::check_morph_input(F, pos_a, pos_b, "write_morph_glb");
  MorphSurface surface;
  surface.F = F, surface.pos_a = pos_a, surface.pos_b = pos_b;
  write_morph_glb(path, surface);
}

}  // namespace sm
