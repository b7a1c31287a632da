#include "attributes.hpp"

#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstring>
#include <sstream>
#include <unordered_map>

#include "errors.hpp"

namespace sm {

namespace {
void check_image_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": texture image: no such file");
  if (fs::is_directory(path, ec)) throw InputError(path + ": texture image: is a directory");
}
[[noreturn]] void undecodable(const std::string& path) {
  const char* why = stbi_failure_reason();
  throw InputError(path + ": texture image cannot be decoded (" + std::string(why ? why : "unknown reason") +
                   "; PNG, JPEG, BMP and TGA are read)");
}
}  // namespace

void check_image(const std::string& path) {
  check_image_file(path);
  int w = 0, h = 0, channels = 0;
  if (!stbi_info(path.c_str(), &w, &h, &channels)) undecodable(path);
  if (w <= 0 || h <= 0) throw InputError(path + ": texture image has no pixels");
}

Image read_image(const std::string& path) {
  check_image_file(path);
  int w = 0, h = 0, channels = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &channels, 4);
  if (!data) undecodable(path);
  Image img;
  img.path = path;
  img.width = w;
  img.height = h;
  img.rgba.assign(data, data + static_cast<size_t>(w) * h * 4);
  stbi_image_free(data);
  if (img.empty()) throw InputError(path + ": texture image has no pixels");
  return img;
}

Eigen::Vector4d sample_image(const Image& image, double u, double v) {
  if (image.empty()) return Eigen::Vector4d::Ones();
  const int w = image.width, h = image.height;
  // texel centres at (i + 0.5) / w; v up, rows top first
  const double x = (u - std::floor(u)) * w - 0.5, y = (1 - (v - std::floor(v))) * h - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const double ax = x - fx, ay = y - fy;
  auto wrap = [](long i, int n) { return static_cast<int>(((i % n) + n) % n); };
  const int x0 = wrap(static_cast<long>(fx), w), x1 = wrap(static_cast<long>(fx) + 1, w);
  const int y0 = wrap(static_cast<long>(fy), h), y1 = wrap(static_cast<long>(fy) + 1, h);
  auto texel = [&](int xi, int yi) -> Eigen::Vector4d {  // a value: an Eigen expression would outlive its operands
    const std::uint8_t* p = image.rgba.data() + (static_cast<size_t>(yi) * w + xi) * 4;
    return Eigen::Vector4d(p[0], p[1], p[2], p[3]) / 255.0;
  };
  return (1 - ay) * ((1 - ax) * texel(x0, y0) + ax * texel(x1, y0)) + ay * ((1 - ax) * texel(x0, y1) + ax * texel(x1, y1));
}

std::string SurfaceAttributes::describe() const {
  if (empty()) return "none";
  std::ostringstream os;
  const char* sep = "";
  if (has_colour()) os << "vertex colours", sep = ", ";
  if (has_uv()) {
    os << sep << "texture coordinates (" << uv.rows() << ")";
    sep = ", ";
  }
  if (has_texture()) os << sep << "texture " << texture->width << " x " << texture->height << " (" << texture->path << ")";
  return os.str();
}

void check_attributes(const SurfaceAttributes& a, int num_vertices, const Faces& F, const std::string& what) {
  if (a.has_colour()) {
    if (a.colour.rows() != num_vertices)
      throw InputError(what + ": " + std::to_string(a.colour.rows()) + " vertex colours for " + std::to_string(num_vertices) +
                       " vertices");
    if (!a.colour.allFinite() || a.colour.minCoeff() < 0 || a.colour.maxCoeff() > 1)
      throw InputError(what + ": vertex colours must be finite and within 0..1");
  }
  if (a.has_uv()) {
    if (a.uv_faces.rows() != F.rows())
      throw InputError(what + ": texture coordinates for " + std::to_string(a.uv_faces.rows()) + " faces, the mesh has " +
                       std::to_string(F.rows()));
    if (a.uv_faces.minCoeff() < 0 || a.uv_faces.maxCoeff() >= a.uv.rows())
      throw InputError(what + ": a face refers to a texture coordinate out of range (0.." + std::to_string(a.uv.rows() - 1) + ")");
    if (!a.uv.allFinite()) throw InputError(what + ": non-finite texture coordinates");
  }
}

Eigen::Vector4d corner_colour(const SurfaceAttributes& a, const Faces& F, int f, int k) {
  Eigen::Vector4d c = Eigen::Vector4d::Ones();
  if (a.has_colour()) c = a.colour.row(F(f, k)).transpose();
  if (a.has_texture()) {
    const int t = a.uv_faces(f, k);
    c = c.cwiseProduct(sample_image(*a.texture, a.uv(t, 0), a.uv(t, 1)));
  }
  return c;
}

void index_corner_uv(const TexCoords& corner_uv, TexCoords& uv, Faces& uv_faces) {
  const Eigen::Index nc = corner_uv.rows();
  // keyed by the bits (+0.0 for -0.0, so that equal values are one key)
  struct Key {
    std::uint64_t u, v;
    bool operator==(const Key& o) const { return u == o.u && v == o.v; }
  };
  struct Hash {
    size_t operator()(const Key& k) const { return std::hash<std::uint64_t>()(k.u * 0x9E3779B97F4A7C15ull ^ k.v); }
  };
  auto bits = [](double x) {
    x = x == 0 ? 0.0 : x;
    std::uint64_t b;
    std::memcpy(&b, &x, sizeof b);
    return b;
  };
  std::unordered_map<Key, int, Hash> seen;
  seen.reserve(static_cast<size_t>(nc));
  std::vector<int> index(static_cast<size_t>(nc));
  std::vector<Eigen::Index> first;
  for (Eigen::Index c = 0; c < nc; ++c) {
    const auto it = seen.emplace(Key{bits(corner_uv(c, 0)), bits(corner_uv(c, 1))}, static_cast<int>(first.size()));
    if (it.second) first.push_back(c);
    index[static_cast<size_t>(c)] = it.first->second;
  }
  uv.resize(static_cast<Eigen::Index>(first.size()), 2);
  for (size_t r = 0; r < first.size(); ++r) uv.row(static_cast<Eigen::Index>(r)) = corner_uv.row(first[r]);
  uv_faces = Eigen::Map<const Faces>(index.data(), nc / 3, 3);
}

SplitMesh split_vertices(const Faces& F, int num_vertices, const Eigen::MatrixXd& keys) {
  SplitMesh s;
  s.F = F;
  const Eigen::Index nf = F.rows();
  if (keys.cols() == 0 || keys.rows() == 0) {
    s.source.resize(static_cast<size_t>(num_vertices));
    s.corner.assign(static_cast<size_t>(num_vertices), -1);
    for (int i = 0; i < num_vertices; ++i) s.source[static_cast<size_t>(i)] = i;
    for (Eigen::Index f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) s.corner[static_cast<size_t>(F(f, k))] = static_cast<int>(3 * f + k);
    return s;
  }
  // Per original vertex, the distinct key rows seen at its corners and their split vertex.
  std::vector<std::vector<std::pair<Eigen::Index, int>>> at(static_cast<size_t>(num_vertices));
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Index c = 3 * f + k;
      auto& list = at[static_cast<size_t>(F(f, k))];
      int id = -1;
      for (const auto& [rep, v] : list)
        if (keys.row(rep) == keys.row(c)) {
          id = v;
          break;
        }
      if (id < 0) {
        id = static_cast<int>(s.source.size());
        s.source.push_back(F(f, k));
        s.corner.push_back(static_cast<int>(c));
        list.emplace_back(c, id);
      }
      s.F(f, k) = id;
    }
  for (int v = 0; v < num_vertices; ++v)  // a vertex of no face stays, as itself
    if (at[static_cast<size_t>(v)].empty()) {
      s.source.push_back(v);
      s.corner.push_back(-1);
    }
  return s;
}

}  // namespace sm
