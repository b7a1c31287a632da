#include "mesh_io.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>

#include "atomic_file.hpp"
#include "errors.hpp"

namespace sm {
namespace {

namespace fs = std::filesystem;

// The readers below are strict and self-contained: OpenMesh's readers (used before) parse
// coordinates as float, silently drop or repair malformed faces, ignore data beyond the declared
// counts, read uninitialised indices from malformed OFF face lines, and loop without end or
// allocate without bound on some truncated PLY and OFF headers. Every problem here is an
// InputError naming the file, the line (text formats) and what is wrong; nothing is merged,
// dropped or repaired, except that STL's unshared facet corners are merged by exact position
// (STL has no vertex indices).
struct Soup {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int>> polygons;
  // Attributes (attributes.hpp), when the file has them: colours per point (all or none), texture
  // coordinates with per-corner indices (polygon_uv[f] parallel to polygons[f], all faces or none),
  // the texture image's path (checked and decoded by read_mesh) and what named it, for messages.
  std::vector<Eigen::Vector4d> colours;
  std::vector<Eigen::Vector2d> uvs;
  std::vector<std::vector<int>> polygon_uv;
  std::string material, texture_path, texture_named_by;
  std::vector<std::string> notes;  ///< attributes present but not carried, and why
};

[[noreturn]] void fail(const std::string& path, const std::string& why) { throw InputError(path + ": " + why); }
[[noreturn]] void fail_line(const std::string& path, long line, const std::string& why) {
  fail(path, "line " + std::to_string(line) + ": " + why);
}
// line < 0: a binary file, no line to name.
[[noreturn]] void fail_at(const std::string& path, long line, const std::string& why) {
  if (line >= 0) fail_line(path, line, why);
  fail(path, why);
}

std::string too_few_corners(long face, long corners) {
  return "face " + std::to_string(face) + " has " + std::to_string(corners) + " corners (at least 3 needed)";
}

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

std::string short_number(double v) {
  std::ostringstream os;
  os << std::setprecision(3) << v;
  return os.str();
}

// Text from the file, for a message: at most 40 characters, non-printable ones as '?'.
std::string shown(const std::string& text) {
  std::string r;
  for (unsigned char c : text.substr(0, 40)) r += std::isprint(c) ? static_cast<char>(c) : '?';
  return text.size() > 40 ? r + "..." : r;
}

std::vector<std::string> tokens(const std::string& line) {
  std::vector<std::string> t;
  std::istringstream ls(line);
  std::string w;
  while (ls >> w) t.push_back(w);
  return t;
}

bool parse_real(const std::string& tok, double& out) {
  if (tok.empty()) return false;
  char* end = nullptr;
  out = std::strtod(tok.c_str(), &end);
  return end && *end == '\0';
}

// A decimal integer (optional sign, digits only) that fits in a long.
bool parse_integer(const std::string& tok, long& out) {
  size_t k = (!tok.empty() && (tok[0] == '-' || tok[0] == '+')) ? 1 : 0;
  if (k == tok.size() || tok.size() - k > 18) return false;
  for (size_t q = k; q < tok.size(); ++q)
    if (!std::isdigit(static_cast<unsigned char>(tok[q]))) return false;
  out = std::stol(tok);
  return true;
}

Eigen::Vector3d parse_point(const std::string& path, long line, long index, const std::vector<std::string>& t,
                            size_t first) {
  if (t.size() < first + 3)
    fail_line(path, line, "vertex " + std::to_string(index) + " has fewer than 3 coordinates");
  Eigen::Vector3d p;
  for (int k = 0; k < 3; ++k) {
    const std::string& tok = t[first + k];
    if (!parse_real(tok, p[k]))
      fail_line(path, line, "vertex " + std::to_string(index) + " has a malformed coordinate '" + shown(tok) + "'");
    if (!std::isfinite(p[k]))
      fail_line(path, line, "vertex " + std::to_string(index) + " has a non-finite coordinate '" + shown(tok) + "'");
  }
  return p;
}

// The non-blank lines of a text, numbered from 1, with everything from '#' removed when
// hash_comments.
class LineReader {
 public:
  LineReader(std::istream& in, bool hash_comments) : in_(in), hash_(hash_comments) {}
  bool next(std::string& line) {
    while (std::getline(in_, line)) {
      ++no_;
      if (hash_) {
        const auto h = line.find('#');
        if (h != std::string::npos) line.resize(h);
      }
      if (line.find_first_not_of(" \t\r\f\v") != std::string::npos) return true;
    }
    return false;
  }
  long line() const { return no_; }

 private:
  std::istream& in_;
  bool hash_;
  long no_ = 0;
};

// A vertex index of a face, 0-based, checked against nv.
int face_index(const std::string& path, long line, long face, const std::string& tok, long nv) {
  long i = 0;
  if (!parse_integer(tok, i)) fail_line(path, line, "face " + std::to_string(face) + " has a malformed vertex index '" + shown(tok) + "'");
  if (i < 0 || i >= nv)
    fail_line(path, line, "face " + std::to_string(face) + " refers to vertex " + tok + ", out of range (0.." +
                              std::to_string(nv - 1) + ")");
  return static_cast<int>(i);
}

void check_count(const std::string& path, long count, const char* what, std::uintmax_t file_size) {
  // every record takes at least one byte: a larger count is a corrupt header, not a big mesh
  if (count < 0 || static_cast<std::uintmax_t>(count) > file_size)
    fail(path, std::string("header declares ") + std::to_string(count) + " " + what + ", impossible in a file of " +
                   std::to_string(file_size) + " bytes");
}

// Colour components as read (3 or 4 tokens after `first`), for one vertex; integer tokens mean
// 0..255 (the caller decides for the whole file), reals 0..1.
bool parse_colour(const std::string& path, long line, long index, const std::vector<std::string>& t, size_t first,
                  size_t count, Eigen::Vector4d& c, bool& all_integer) {
  c = Eigen::Vector4d(0, 0, 0, -1);  // alpha -1: not given (opaque), see normalise_colours
  for (size_t k = 0; k < count; ++k) {
    const std::string& tok = t[first + k];
    if (!parse_real(tok, c[static_cast<int>(k)]) || !std::isfinite(c[static_cast<int>(k)]))
      fail_line(path, line, "vertex " + std::to_string(index) + " has a malformed colour component '" + shown(tok) + "'");
    long ignored = 0;
    if (!parse_integer(tok, ignored)) all_integer = false;
    if (c[static_cast<int>(k)] < 0 || c[static_cast<int>(k)] > 255)
      fail_line(path, line, "vertex " + std::to_string(index) + " has a colour component '" + shown(tok) +
                                "' outside 0..1 (reals) and 0..255 (integers)");
  }
  return true;
}

// Colours of a file read as 0..255 integers (every component an integer token) or as 0..1 reals;
// an alpha not given is opaque.
void normalise_colours(const std::string& path, std::vector<Eigen::Vector4d>& colours, bool all_integer) {
  for (size_t i = 0; i < colours.size(); ++i) {
    Eigen::Vector4d& c = colours[i];
    const bool alpha = c[3] >= 0;
    if (all_integer) {
      c /= 255.0;
    } else if (c.maxCoeff() > 1) {
      fail(path, "vertex " + std::to_string(i) + " has a real colour component above 1 (real colours are 0..1, "
                 "0..255 colours are written as integers)");
    }
    if (!alpha) c[3] = 1;
  }
}

std::string join_from(const std::vector<std::string>& t, size_t first) {
  std::string r;
  for (size_t k = first; k < t.size(); ++k) r += (k > first ? " " : "") + t[k];
  return r;
}

// An .mtl file's materials with a diffuse texture (map_Kd): name -> image path (relative paths
// resolved against the .mtl's folder). Options of map_Kd (-o u v w, -s, -bm, -clamp, ...) are skipped.
std::map<std::string, std::string> read_mtl(const std::string& mtl, const std::string& named_by) {
  std::ifstream in(mtl, std::ios::binary);
  std::error_code ec;
  if (!fs::exists(mtl, ec)) fail(mtl, "material library named by " + named_by + ": no such file");
  if (!in || fs::is_directory(mtl, ec)) fail(mtl, "material library named by " + named_by + ": cannot be read");
  LineReader lr(in, true);
  std::string line, current;
  std::map<std::string, std::string> maps;
  while (lr.next(line)) {
    const auto t = tokens(line);
    if (t[0] == "newmtl") {
      current = join_from(t, 1);
    } else if (t[0] == "map_Kd") {
      size_t k = 1;
      while (k < t.size() && t[k].size() > 1 && t[k][0] == '-') {  // an option and its values
        ++k;
        double x = 0;
        while (k + 1 < t.size() && (parse_real(t[k], x) || t[k] == "on" || t[k] == "off")) ++k;
      }
      if (k >= t.size()) fail_line(mtl, lr.line(), "map_Kd names no image file");
      fs::path img = join_from(t, k);
      if (img.is_relative()) img = fs::path(mtl).parent_path() / img;
      maps[current] = img.lexically_normal().string() + "\n" + mtl + ":" + std::to_string(lr.line());
    }
  }
  return maps;
}

Soup read_obj(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  LineReader lr(in, true);
  Soup s;
  std::vector<long> face_line;
  std::vector<std::string> face_material;
  std::map<std::string, std::string> materials;  // name -> "image\nwhere named"
  std::string line, material;
  long coloured = 0, faces_with_uv = 0;
  bool all_integer = true;
  while (lr.next(line)) {
    const auto t = tokens(line);
    if (t[0] == "v") {
      const long index = static_cast<long>(s.points.size());
      s.points.push_back(parse_point(path, lr.line(), index, t, 1));
      if (t.size() == 7 || t.size() == 8) {  // v x y z r g b [a]
        Eigen::Vector4d c;
        parse_colour(path, lr.line(), index, t, 4, t.size() - 4, c, all_integer);
        s.colours.resize(static_cast<size_t>(index), Eigen::Vector4d(-1, -1, -1, -1));  // vertices without: marked
        s.colours.push_back(c);
        ++coloured;
      }
    } else if (t[0] == "vt") {
      Eigen::Vector2d uv(0, 0);
      if (t.size() < 2) fail_line(path, lr.line(), "texture coordinate " + std::to_string(s.uvs.size()) + " has no values");
      for (size_t k = 1; k < std::min<size_t>(t.size(), 3); ++k)
        if (!parse_real(t[k], uv[static_cast<int>(k - 1)]) || !std::isfinite(uv[static_cast<int>(k - 1)]))
          fail_line(path, lr.line(), "texture coordinate " + std::to_string(s.uvs.size()) + " has a malformed value '" +
                                         shown(t[k]) + "'");
      s.uvs.push_back(uv);
    } else if (t[0] == "f") {
      const long face = static_cast<long>(s.polygons.size());
      if (t.size() < 4) fail_line(path, lr.line(), too_few_corners(face, static_cast<long>(t.size()) - 1));
      std::vector<int> poly, poly_uv;
      for (size_t k = 1; k < t.size(); ++k) {
        const size_t slash = t[k].find('/');
        const std::string v = t[k].substr(0, slash);  // "v", "v/vt", "v//vn", "v/vt/vn"
        long i = 0;
        if (!parse_integer(v, i))
          fail_line(path, lr.line(), "face " + std::to_string(face) + " has a malformed vertex index '" + shown(t[k]) + "'");
        if (i == 0) fail_line(path, lr.line(), "face " + std::to_string(face) + " has vertex index 0 (OBJ indices start at 1)");
        const long idx = i > 0 ? i - 1 : static_cast<long>(s.points.size()) + i;  // negative: relative to the end
        if (idx < 0 || idx > std::numeric_limits<int>::max())
          fail_line(path, lr.line(), "face " + std::to_string(face) + " refers to vertex " + v + ", out of range");
        poly.push_back(static_cast<int>(idx));
        if (slash == std::string::npos) continue;
        const size_t slash2 = t[k].find('/', slash + 1);
        const std::string vt = t[k].substr(slash + 1, slash2 == std::string::npos ? std::string::npos : slash2 - slash - 1);
        if (vt.empty()) continue;
        long j = 0;
        if (!parse_integer(vt, j) || j == 0)
          fail_line(path, lr.line(), "face " + std::to_string(face) + " has a malformed texture coordinate index '" + shown(t[k]) + "'");
        const long jdx = j > 0 ? j - 1 : static_cast<long>(s.uvs.size()) + j;
        if (jdx < 0 || jdx >= static_cast<long>(s.uvs.size()))
          fail_line(path, lr.line(), "face " + std::to_string(face) + " refers to texture coordinate " + vt + ", out of range (1.." +
                                         std::to_string(s.uvs.size()) + ")");
        poly_uv.push_back(static_cast<int>(jdx));
      }
      if (!poly_uv.empty() && poly_uv.size() != poly.size())
        fail_line(path, lr.line(), "face " + std::to_string(face) + " gives texture coordinates for some corners only");
      if (!poly_uv.empty()) ++faces_with_uv;
      s.polygons.push_back(std::move(poly));
      s.polygon_uv.push_back(std::move(poly_uv));
      face_line.push_back(lr.line());
      face_material.push_back(material);
    } else if (t[0] == "mtllib") {
      if (t.size() < 2) fail_line(path, lr.line(), "mtllib names no file");
      fs::path lib = join_from(t, 1);
      if (lib.is_relative()) lib = fs::path(path).parent_path() / lib;
      for (const auto& [name, img] : read_mtl(lib.lexically_normal().string(), path + ":" + std::to_string(lr.line())))
        materials[name] = img;
    } else if (t[0] == "usemtl") {
      material = join_from(t, 1);
    }
    // vn, vp, g, o, s, l, p, ...: not part of the surface
  }
  const long nv = static_cast<long>(s.points.size());
  for (size_t f = 0; f < s.polygons.size(); ++f)
    for (int i : s.polygons[f])
      if (i >= nv)
        fail_line(path, face_line[f], "face " + std::to_string(f) + " refers to vertex " + std::to_string(i + 1) +
                                          ", out of range (1.." + std::to_string(nv) + ")");
  // Attributes are carried only when they are consistent over the whole surface.
  if (coloured > 0 && coloured < nv) {
    s.notes.push_back("vertex colours on " + std::to_string(coloured) + " of " + std::to_string(nv) + " vertices only: not carried");
    s.colours.clear();
  } else if (coloured > 0) {
    normalise_colours(path, s.colours, all_integer);
  }
  const long nf = static_cast<long>(s.polygons.size());
  if (faces_with_uv > 0 && faces_with_uv < nf) {
    s.notes.push_back("texture coordinates on " + std::to_string(faces_with_uv) + " of " + std::to_string(nf) +
                      " faces only: not carried");
    faces_with_uv = 0;
  }
  if (faces_with_uv == 0) {
    s.uvs.clear(), s.polygon_uv.clear();
    return s;
  }
  // The texture: the diffuse map of the materials the faces use (one image for the whole surface).
  std::map<std::string, std::string> used;  // image -> where named
  for (size_t f = 0; f < face_material.size(); ++f) {
    const auto it = materials.find(face_material[f]);
    if (it == materials.end()) continue;
    const size_t nl = it->second.find('\n');
    used.emplace(it->second.substr(0, nl), it->second.substr(nl + 1));
  }
  if (used.size() == 1) {
    s.texture_path = used.begin()->first;
    s.texture_named_by = used.begin()->second;
    for (const std::string& m : face_material)
      if (materials.count(m)) s.material = m;
  } else if (used.size() > 1) {
    s.notes.push_back("the faces use " + std::to_string(used.size()) +
                      " texture images (one per mesh is carried): texture coordinates carried, no image");
  }
  return s;
}

Soup read_off(const std::string& path, std::uintmax_t file_size) {
  std::ifstream in(path, std::ios::binary);
  LineReader lr(in, true);
  std::string line;
  if (!lr.next(line)) fail(path, "contains no OFF header");
  auto t = tokens(line);
  const std::string kw = t[0];
  // [ST][C][N]OFF: per-vertex texture coordinates, colours, normals after x y z (ignored here)
  const bool off_kw = kw.size() >= 3 && kw.compare(kw.size() - 3, 3, "OFF") == 0 &&
                      kw.find_first_not_of("STCNOF") == std::string::npos;
  if (!off_kw) {
    if (kw.find("OFF") != std::string::npos)
      fail_line(path, lr.line(), "OFF variant '" + shown(kw) + "' is not supported (4D, n-D and BINARY OFF are not read)");
    fail_line(path, lr.line(), "not an OFF file (the first keyword is '" + shown(kw) + "', expected OFF)");
  }
  t.erase(t.begin());
  if (!t.empty() && t[0] == "BINARY") fail_line(path, lr.line(), "binary OFF is not supported");
  if (t.empty()) {
    if (!lr.next(line)) fail(path, "truncated OFF header (expected vertex and face counts)");
    t = tokens(line);
  }
  long nv = 0, nf = 0, ne = 0;
  if (t.size() < 2 || t.size() > 3 || !parse_integer(t[0], nv) || !parse_integer(t[1], nf) ||
      (t.size() == 3 && !parse_integer(t[2], ne)))
    fail_line(path, lr.line(), "malformed OFF counts '" + shown(line) + "' (expected: vertices faces [edges])");
  check_count(path, nv, "vertices", file_size);
  check_count(path, nf, "faces", file_size);
  Soup s;
  s.points.reserve(static_cast<size_t>(nv));
  // A vertex line: x y z [nx ny nz] [r g b [a]] [s t], by the keyword's N, C and ST.
  const std::string prefix = kw.substr(0, kw.size() - 3);
  const bool has_st = prefix.find("ST") != std::string::npos, has_c = prefix.find('C') != std::string::npos;
  const size_t colour_first = 3 + (prefix.find('N') != std::string::npos ? 3 : 0), fixed = colour_first + (has_st ? 2 : 0);
  bool colours_ok = has_c, all_integer = true;
  for (long i = 0; i < nv; ++i) {
    if (!lr.next(line))
      fail(path, "truncated: header declares " + std::to_string(nv) + " vertices, " + std::to_string(i) + " present");
    const auto vt = tokens(line);
    s.points.push_back(parse_point(path, lr.line(), i, vt, 0));
    const size_t nc = vt.size() >= fixed ? vt.size() - fixed : 0;
    if (colours_ok && nc != 3 && nc != 4) {
      s.notes.push_back(kw + " vertex " + std::to_string(i) + " has " + std::to_string(nc) +
                        " colour values (3 or 4 are read; colour-map indices are not): vertex colours not carried");
      colours_ok = false;
      s.colours.clear();
    }
    if (colours_ok) {
      Eigen::Vector4d c;
      parse_colour(path, lr.line(), i, vt, colour_first, nc, c, all_integer);
      s.colours.push_back(c);
    }
    if (has_st && vt.size() >= fixed) {
      Eigen::Vector2d uv;
      const size_t st = has_c ? vt.size() - 2 : colour_first;  // after the colour, whose size varies
      for (int k = 0; k < 2; ++k)
        if (!parse_real(vt[st + k], uv[k]) || !std::isfinite(uv[k]))
          fail_line(path, lr.line(), "vertex " + std::to_string(i) + " has a malformed texture coordinate '" +
                                         shown(vt[st + k]) + "'");
      s.uvs.push_back(uv);
    } else if (has_st) {
      fail_line(path, lr.line(), "vertex " + std::to_string(i) + " lacks the texture coordinates " + kw + " declares");
    }
  }
  if (colours_ok) normalise_colours(path, s.colours, all_integer);
  s.polygons.reserve(static_cast<size_t>(nf));
  for (long f = 0; f < nf; ++f) {
    if (!lr.next(line))
      fail(path, "truncated: header declares " + std::to_string(nf) + " faces, " + std::to_string(f) + " present");
    t = tokens(line);
    long k = 0;
    if (!parse_integer(t[0], k)) {
      double x = 0;
      fail_line(path, lr.line(), "face " + std::to_string(f) + " has a malformed corner count '" + shown(t[0]) + "'" +
                                     (parse_real(t[0], x) ? " (more vertex lines than the " + std::to_string(nv) + " declared?)" : ""));
    }
    if (k < 3) fail_line(path, lr.line(), too_few_corners(f, k));
    if (static_cast<long>(t.size()) - 1 < k)
      fail_line(path, lr.line(), "face " + std::to_string(f) + " declares " + std::to_string(k) + " corners but lists " +
                                     std::to_string(t.size() - 1) + " (truncated face line?)");
    std::vector<int> poly;
    for (long q = 1; q <= k; ++q) poly.push_back(face_index(path, lr.line(), f, t[q], nv));
    if (has_st) s.polygon_uv.push_back(poly);  // per-vertex coordinates
    s.polygons.push_back(std::move(poly));  // values after the indices: a face colour (ignored)
  }
  if (lr.next(line)) fail_line(path, lr.line(), "data after the " + std::to_string(nf) + " declared faces");
  return s;
}

// PLY (ascii, binary_little_endian, binary_big_endian 1.0).
struct PlyProperty {
  bool list = false;
  std::string count_type, type, name;
};
struct PlyElement {
  std::string name;
  long count = 0;
  std::vector<PlyProperty> props;
};

int ply_type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

// A binary PLY value of type t at p (size checked by the caller), as double.
double ply_binary_value(const unsigned char* p, const std::string& t, bool swap) {
  unsigned char b[8];
  const int n = ply_type_size(t);
  for (int k = 0; k < n; ++k) b[k] = swap ? p[n - 1 - k] : p[k];
  auto get = [&](auto v) {
    std::memcpy(&v, b, sizeof v);
    return static_cast<double>(v);
  };
  if (t == "char" || t == "int8") return get(std::int8_t());
  if (t == "uchar" || t == "uint8") return get(std::uint8_t());
  if (t == "short" || t == "int16") return get(std::int16_t());
  if (t == "ushort" || t == "uint16") return get(std::uint16_t());
  if (t == "int" || t == "int32") return get(std::int32_t());
  if (t == "uint" || t == "uint32") return get(std::uint32_t());
  if (t == "float" || t == "float32") return get(float());
  return get(double());
}

Soup read_ply(const std::string& path, std::uintmax_t file_size) {
  std::ifstream in(path, std::ios::binary);
  LineReader lr(in, false);
  std::string line;
  auto header_line = [&]() {
    if (!lr.next(line)) fail(path, "truncated PLY header (no end_header line)");
    return tokens(line);
  };
  if (header_line() != std::vector<std::string>{"ply"}) fail(path, "not a PLY file (the first line is not 'ply')");
  std::string format, texture_file;
  long texture_line = 0;
  std::vector<PlyElement> elements;
  for (;;) {
    const auto t = header_line();
    const long lineno = lr.line();
    if (t[0] == "comment" && t.size() >= 3 && (t[1] == "TextureFile" || t[1] == "texturefile")) {  // MeshLab, Blender
      texture_file = join_from(t, 2);
      texture_line = lineno;
      continue;
    }
    if (t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") break;
    if (t[0] == "format") {
      if (t.size() != 3 || (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian"))
        fail_line(path, lineno, "unsupported PLY format '" + shown(line) + "'");
      format = t[1];
    } else if (t[0] == "element") {
      PlyElement e;
      if (t.size() != 3 || !parse_integer(t[2], e.count)) fail_line(path, lineno, "malformed PLY element line '" + shown(line) + "'");
      check_count(path, e.count, ("'" + shown(t[1]) + "' elements").c_str(), file_size);
      e.name = t[1];
      elements.push_back(e);
    } else if (t[0] == "property") {
      if (elements.empty()) fail_line(path, lineno, "PLY property before any element");
      PlyProperty pr;
      if (t.size() == 5 && t[1] == "list") {
        pr.list = true, pr.count_type = t[2], pr.type = t[3], pr.name = t[4];
        if (!ply_type_size(pr.count_type) || pr.count_type == "float" || pr.count_type == "float32" ||
            pr.count_type == "double" || pr.count_type == "float64")
          fail_line(path, lineno, "unsupported PLY list count type '" + shown(pr.count_type) + "'");
      } else if (t.size() == 3) {
        pr.type = t[1], pr.name = t[2];
      } else {
        fail_line(path, lineno, "malformed PLY property line '" + shown(line) + "'");
      }
      if (!ply_type_size(pr.type)) fail_line(path, lineno, "unknown PLY property type '" + shown(pr.type) + "'");
      elements.back().props.push_back(pr);
    } else {
      fail_line(path, lineno, "unknown PLY header line '" + shown(line) + "'");
    }
    if (lr.line() > 100000) fail(path, "PLY header has no end_header line in its first 100000 lines");
  }
  if (format.empty()) fail(path, "PLY header has no format line");
  // Which element and properties carry the mesh.
  int ev = -1, ef = -1;
  for (size_t k = 0; k < elements.size(); ++k) {
    if (elements[k].name == "vertex") ev = static_cast<int>(k);
    if (elements[k].name == "face") ef = static_cast<int>(k);
  }
  if (ev < 0) fail(path, "PLY header has no 'vertex' element");
  if (ef < 0) fail(path, "PLY header has no 'face' element");
  int px = -1, py = -1, pz = -1, pf = -1;
  for (size_t q = 0; q < elements[ev].props.size(); ++q) {
    const auto& pr = elements[ev].props[q];
    if (pr.list) continue;
    if (pr.name == "x") px = static_cast<int>(q);
    if (pr.name == "y") py = static_cast<int>(q);
    if (pr.name == "z") pz = static_cast<int>(q);
  }
  if (px < 0 || py < 0 || pz < 0) fail(path, "PLY vertex element lacks one of the properties x, y, z");
  for (size_t q = 0; q < elements[ef].props.size(); ++q) {
    const auto& pr = elements[ef].props[q];
    if (pr.list && (pr.name == "vertex_indices" || pr.name == "vertex_index")) pf = static_cast<int>(q);
  }
  if (pf < 0) fail(path, "PLY face element has no list property vertex_indices");
  // Attributes: vertex colours (red green blue [alpha]), per-vertex texture coordinates
  // (texture_u/texture_v, s/t, u/v, texture_s/texture_t) or per-corner ones (face list texcoord).
  int pc[4] = {-1, -1, -1, -1}, pu = -1, pv = -1, ptc = -1;
  double colour_scale[4] = {1, 1, 1, 1};
  for (size_t q = 0; q < elements[ev].props.size(); ++q) {
    const auto& pr = elements[ev].props[q];
    if (pr.list) continue;
    const std::string& n = pr.name;
    const int qi = static_cast<int>(q);
    for (int c = 0; c < 4; ++c)
      if (n == std::array<const char*, 4>{"red", "green", "blue", "alpha"}[c] ||
          n == std::array<const char*, 4>{"diffuse_red", "diffuse_green", "diffuse_blue", "diffuse_alpha"}[c]) {
        pc[c] = qi;
        const int size = ply_type_size(pr.type);
        const bool real = pr.type.find("float") != std::string::npos || pr.type == "double";
        colour_scale[c] = real ? 1.0 : size == 1 ? 255.0 : size == 2 ? 65535.0 : 4294967295.0;
      }
    if (n == "texture_u" || n == "s" || n == "u" || n == "texture_s") pu = qi;
    if (n == "texture_v" || n == "t" || n == "v" || n == "texture_t") pv = qi;
  }
  for (size_t q = 0; q < elements[ef].props.size(); ++q)
    if (elements[ef].props[q].list && elements[ef].props[q].name == "texcoord") ptc = static_cast<int>(q);
  const bool colours = pc[0] >= 0 && pc[1] >= 0 && pc[2] >= 0;
  const bool vertex_uv = pu >= 0 && pv >= 0 && ptc < 0;
  const long nv = elements[ev].count;

  Soup s;
  s.points.reserve(static_cast<size_t>(nv));
  s.polygons.reserve(static_cast<size_t>(elements[ef].count));
  auto name_texture = [&] {  // the image named in the header, relative to the PLY's folder
    if (texture_file.empty() || s.polygon_uv.empty()) return;
    fs::path img = texture_file;
    if (img.is_relative()) img = fs::path(path).parent_path() / img;
    s.texture_path = img.lexically_normal().string();
    s.texture_named_by = path + ":" + std::to_string(texture_line);
  };
  auto take_face = [&](long f, const std::vector<double>& idx, long where) {
    std::vector<int> poly;
    for (double v : idx) {
      if (!(v >= 0 && v < static_cast<double>(nv)) || v != std::floor(v)) {
        std::ostringstream os;
        os << "face " << f << " refers to vertex " << v << ", out of range (0.." << nv - 1 << ")";
        fail_at(path, where, os.str());
      }
      poly.push_back(static_cast<int>(v));
    }
    if (poly.size() < 3) fail_at(path, where, too_few_corners(f, static_cast<long>(poly.size())));
    s.polygons.push_back(std::move(poly));
  };
  // One value of property q of record r of element k (both encodings); where: its line, or -1.
  Eigen::Vector3d rec_point(0, 0, 0);
  Eigen::Vector4d rec_colour(0, 0, 0, 1);
  Eigen::Vector2d rec_uv(0, 0);
  std::vector<double> rec_idx, rec_tc;
  auto take_value = [&](size_t k, size_t q, long r, double v, long where, const std::string& tok) {
    const int kk = static_cast<int>(k), qq = static_cast<int>(q);
    if (kk == ev && (qq == px || qq == py || qq == pz)) {
      if (!std::isfinite(v))
        fail_at(path, where, "vertex " + std::to_string(r) + " has a non-finite coordinate" +
                                 (tok.empty() ? "" : " '" + shown(tok) + "'"));
      rec_point[qq == px ? 0 : qq == py ? 1 : 2] = v;
    }
    if (kk == ev && colours)
      for (int c = 0; c < 4; ++c)
        if (qq == pc[c]) {
          const double x = v / colour_scale[c];
          if (!(x >= 0 && x <= 1))
            fail_at(path, where, "vertex " + std::to_string(r) + " has a colour component " + short_number(v) + " outside " +
                                     (colour_scale[c] == 1 ? "0..1" : "its type's range"));
          rec_colour[c] = x;
        }
    if (kk == ev && vertex_uv && (qq == pu || qq == pv)) {
      if (!std::isfinite(v)) fail_at(path, where, "vertex " + std::to_string(r) + " has a non-finite texture coordinate");
      rec_uv[qq == pu ? 0 : 1] = v;
    }
    if (kk == ef && qq == pf) rec_idx.push_back(v);
    if (kk == ef && qq == ptc) {
      if (!std::isfinite(v)) fail_at(path, where, "face " + std::to_string(r) + " has a non-finite texture coordinate");
      rec_tc.push_back(v);
    }
  };
  auto end_record = [&](size_t k, long r, long where) {
    if (static_cast<int>(k) == ev) {
      s.points.push_back(rec_point);
      if (colours) s.colours.push_back(rec_colour);
      if (vertex_uv) s.uvs.push_back(rec_uv);
    }
    if (static_cast<int>(k) == ef) {
      take_face(r, rec_idx, where);
      if (vertex_uv) s.polygon_uv.push_back(s.polygons.back());
      if (ptc >= 0) {
        if (rec_tc.size() != 2 * rec_idx.size())
          fail_at(path, where, "face " + std::to_string(r) + " has " + std::to_string(rec_tc.size()) + " texcoord values for " +
                                   std::to_string(rec_idx.size()) + " corners (2 per corner needed)");
        std::vector<int> corners;
        for (size_t c = 0; c < rec_idx.size(); ++c) {
          corners.push_back(static_cast<int>(s.uvs.size()));
          s.uvs.emplace_back(rec_tc[2 * c], rec_tc[2 * c + 1]);
        }
        s.polygon_uv.push_back(std::move(corners));
      }
    }
    rec_point.setZero(), rec_idx.clear(), rec_tc.clear();
    rec_colour = Eigen::Vector4d(0, 0, 0, 1), rec_uv.setZero();
  };

  if (format == "ascii") {
    for (size_t k = 0; k < elements.size(); ++k) {
      const PlyElement& e = elements[k];
      for (long r = 0; r < e.count; ++r) {
        if (!lr.next(line))
          fail(path, "truncated: header declares " + std::to_string(e.count) + " '" + e.name + "' elements, " +
                         std::to_string(r) + " present");
        const long lineno = lr.line();
        const auto t = tokens(line);
        size_t at = 0;
        for (size_t q = 0; q < e.props.size(); ++q) {
          const auto& pr = e.props[q];
          long cnt = 1;
          if (pr.list) {
            if (at >= t.size() || !parse_integer(t[at], cnt) || cnt < 0)
              fail_line(path, lineno, "'" + e.name + "' " + std::to_string(r) + ": malformed list count" +
                                          (k > 0 ? " (more '" + elements[k - 1].name + "' records than the " +
                                                       std::to_string(elements[k - 1].count) + " declared?)"
                                                 : std::string()));
            ++at;
          }
          if (at + cnt > t.size())
            fail_line(path, lineno, "'" + e.name + "' " + std::to_string(r) + " has fewer values than its properties need");
          for (long c = 0; c < cnt; ++c, ++at) {
            double v = 0;
            if (!parse_real(t[at], v))
              fail_line(path, lineno, "'" + e.name + "' " + std::to_string(r) + " has a malformed value '" + shown(t[at]) + "'");
            take_value(k, q, r, v, lineno, t[at]);
          }
        }
        if (at != t.size())
          fail_line(path, lineno, "'" + e.name + "' " + std::to_string(r) + " has more values than its properties");
        end_record(k, r, lineno);
      }
    }
    if (lr.next(line)) fail_line(path, lr.line(), "data after the declared elements");
    name_texture();
    return s;
  }
  // Binary: the rest of the file, walked record by record with bounds checks.
  const std::streamoff body_at = in.tellg();
  if (body_at < 0) fail(path, "truncated PLY file");
  std::vector<unsigned char> body(file_size - static_cast<std::uintmax_t>(body_at));
  in.read(reinterpret_cast<char*>(body.data()), static_cast<std::streamsize>(body.size()));
  if (static_cast<size_t>(in.gcount()) != body.size()) fail(path, "could not read the PLY body");
  const bool little = [] {
    const std::uint16_t one = 1;
    unsigned char c;
    std::memcpy(&c, &one, 1);
    return c == 1;
  }();
  const bool swap = (format == "binary_little_endian") != little;
  size_t at = 0;
  auto need = [&](size_t n, const PlyElement& e, long r) {
    if (at + n > body.size())
      fail(path, "truncated: the binary body ends inside '" + e.name + "' element " + std::to_string(r) + " of " +
                     std::to_string(e.count));
  };
  for (size_t k = 0; k < elements.size(); ++k) {
    const PlyElement& e = elements[k];
    for (long r = 0; r < e.count; ++r) {
      for (size_t q = 0; q < e.props.size(); ++q) {
        const auto& pr = e.props[q];
        long cnt = 1;
        if (pr.list) {
          const int cs = ply_type_size(pr.count_type);
          need(cs, e, r);
          const double c = ply_binary_value(body.data() + at, pr.count_type, swap);
          at += cs;
          if (c < 0) fail(path, "'" + e.name + "' element " + std::to_string(r) + " has a negative list count");
          cnt = static_cast<long>(c);
        }
        const int ts = ply_type_size(pr.type);
        need(static_cast<size_t>(cnt) * ts, e, r);
        for (long c = 0; c < cnt; ++c, at += ts) take_value(k, q, r, ply_binary_value(body.data() + at, pr.type, swap), -1, "");
      }
      end_record(k, r, -1);
    }
  }
  if (at != body.size())
    fail(path, std::to_string(body.size() - at) + " bytes after the declared elements (corrupt or mis-declared binary PLY)");
  name_texture();
  return s;
}

// STL, ascii or binary; facet corners merged by exact position (STL has no shared vertices).
Soup read_stl(const std::string& path, std::uintmax_t file_size) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> data(file_size);
  in.read(data.data(), static_cast<std::streamsize>(file_size));
  if (static_cast<std::uintmax_t>(in.gcount()) != file_size) fail(path, "could not be read");
  Soup s;
  std::map<std::array<double, 3>, int> index;
  auto corner = [&](const Eigen::Vector3d& p) {
    const auto it = index.emplace(std::array<double, 3>{p[0], p[1], p[2]}, static_cast<int>(s.points.size()));
    if (it.second) s.points.push_back(p);
    return it.first->second;
  };
  const std::string head(data.begin(), data.begin() + static_cast<long>(std::min<std::uintmax_t>(file_size, 512)));
  const size_t first = head.find_first_not_of(" \t\r\n");
  std::uint32_t n = 0;
  if (file_size >= 84) std::memcpy(&n, data.data() + 80, 4);  // little endian on every supported platform
  const std::uintmax_t expect = 84 + 50 * static_cast<std::uintmax_t>(n);
  // binary when the size matches its facet count or the start holds a NUL byte (some binary
  // headers also begin with "solid")
  const auto scan_end = data.begin() + static_cast<long>(std::min<std::uintmax_t>(file_size, 1024));
  const bool ascii = !(file_size >= 84 && expect == file_size) && std::find(data.begin(), scan_end, '\0') == scan_end &&
                     first != std::string::npos && head.compare(first, 5, "solid") == 0 &&
                     head.find("facet") != std::string::npos;
  if (!ascii) {
    if (file_size < 84) fail(path, "not an STL file (too short for a binary STL, and not ASCII 'solid ... facet')");
    if (expect != file_size)
      fail(path, "binary STL declares " + std::to_string(n) + " facets (" + std::to_string(expect) +
                     " bytes) but the file has " + std::to_string(file_size) + " bytes (truncated or corrupt)");
    for (std::uint32_t f = 0; f < n; ++f) {
      const char* rec = data.data() + 84 + 50 * static_cast<size_t>(f);
      std::vector<int> poly;
      for (int c = 0; c < 3; ++c) {
        float xyz[3];
        std::memcpy(xyz, rec + 12 + 12 * c, 12);
        const Eigen::Vector3d p(xyz[0], xyz[1], xyz[2]);
        if (!p.allFinite()) fail(path, "facet " + std::to_string(f) + " has a non-finite coordinate");
        poly.push_back(corner(p));
      }
      s.polygons.push_back(std::move(poly));
    }
    return s;
  }
  in.clear();
  in.seekg(0);
  LineReader lr(in, false);
  std::string line;
  lr.next(line);  // solid [name]
  std::vector<int> poly;
  bool in_facet = false, ended = false;
  while (lr.next(line)) {
    const auto t = tokens(line);
    const long facet = static_cast<long>(s.polygons.size());
    if (t[0] == "facet") {
      if (in_facet) fail_line(path, lr.line(), "facet " + std::to_string(facet) + " has no endfacet");
      in_facet = true, poly.clear();
    } else if (t[0] == "vertex") {
      if (!in_facet) fail_line(path, lr.line(), "vertex outside a facet");
      poly.push_back(corner(parse_point(path, lr.line(), static_cast<long>(s.points.size()), t, 1)));
    } else if (t[0] == "endfacet") {
      if (!in_facet) fail_line(path, lr.line(), "endfacet without facet");
      if (poly.size() != 3)
        fail_line(path, lr.line(), "facet " + std::to_string(facet) + " has " + std::to_string(poly.size()) + " vertices (3 needed)");
      s.polygons.push_back(poly);
      in_facet = false;
    } else if (t[0] == "endsolid") {
      ended = true;
      break;
    } else if (t[0] != "outer" && t[0] != "endloop") {
      fail_line(path, lr.line(), "unexpected '" + shown(t[0]) + "' in an ASCII STL");
    }
  }
  if (!ended) fail(path, "truncated ASCII STL (no endsolid" + std::string(in_facet ? ", last facet unfinished)" : ")"));
  return s;
}

}  // namespace

TriMesh read_mesh(const std::string& path, ReadInfo* info, SurfaceAttributes* attributes) {
  const std::string ext = lower_extension(path);
  if (ext != ".obj" && ext != ".off" && ext != ".ply" && ext != ".stl")
    throw InputError(path + ": unsupported file extension '" + ext + "' (expected .obj, .off, .ply or .stl)");
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path + ": is a directory, not a mesh file");
  std::uintmax_t size = 0;
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError(path + ": cannot be opened for reading");
    if (probe.peek() == std::ifstream::traits_type::eof()) throw InputError(path + ": file is empty");
    size = fs::file_size(path, ec);
    if (ec) throw InputError(path + ": cannot be opened for reading (" + ec.message() + ")");
  }
  Soup soup = ext == ".obj" ? read_obj(path)
              : ext == ".off" ? read_off(path, size)
              : ext == ".ply" ? read_ply(path, size)
                              : read_stl(path, size);
  if (soup.points.empty()) throw InputError(path + ": contains no vertices");
  if (soup.polygons.empty()) throw InputError(path + ": contains no faces");

  TriMesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(soup.points.size()), 3);
  for (size_t i = 0; i < soup.points.size(); ++i) mesh.V.row(static_cast<Eigen::Index>(i)) = soup.points[i];
  // Scale: the checks and the problem form areas and squared lengths; beyond these bounds they
  // overflow or underflow in double precision.
  const double big = mesh.V.cwiseAbs().maxCoeff();
  if (!(big <= 1e75))
    throw InputError(path + ": coordinates up to " + short_number(big) + " exceed 1e75 (squared areas would overflow); rescale the mesh");
  const double extent = (mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff()).cwiseAbs().maxCoeff();
  if (!(extent >= 1e-75))
    throw InputError(path + (extent == 0 ? std::string(": every vertex is at the same point")
                                         : ": the mesh's extent (largest side of its bounding box) " + short_number(extent) +
                                               " is below 1e-75 (squared areas would underflow); rescale the mesh"));
  // Fan triangulation; per-corner texture coordinates follow the same fans.
  const bool uv = !soup.polygon_uv.empty();
  std::vector<std::array<int, 3>> tris, uv_tris;
  tris.reserve(soup.polygons.size());
  int triangulated = 0;
  for (size_t p = 0; p < soup.polygons.size(); ++p) {
    const auto& poly = soup.polygons[p];
    if (poly.size() > 3) ++triangulated;
    for (size_t k = 1; k + 1 < poly.size(); ++k) {
      tris.push_back({poly[0], poly[k], poly[k + 1]});
      if (uv) uv_tris.push_back({soup.polygon_uv[p][0], soup.polygon_uv[p][k], soup.polygon_uv[p][k + 1]});
    }
  }
  mesh.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f)
    for (int k = 0; k < 3; ++k) mesh.F(static_cast<Eigen::Index>(f), k) = tris[f][k];
  if (info) {
    info->polygons_triangulated = triangulated;
    info->attribute_notes = soup.notes;
  }
  if (!attributes) {  // the texture is not needed, but a file naming a missing or unreadable one is refused alike
    if (!soup.texture_path.empty()) {
      try {
        check_image(soup.texture_path);
      } catch (const InputError& e) {
        throw InputError(std::string(e.what()) + " (named by " + soup.texture_named_by + ")");
      }
    }
    return mesh;
  }
  *attributes = SurfaceAttributes();
  if (!soup.colours.empty()) {
    attributes->colour.resize(static_cast<Eigen::Index>(soup.colours.size()), 4);
    for (size_t i = 0; i < soup.colours.size(); ++i) attributes->colour.row(static_cast<Eigen::Index>(i)) = soup.colours[i];
  }
  if (uv) {
    attributes->uv.resize(static_cast<Eigen::Index>(soup.uvs.size()), 2);
    for (size_t i = 0; i < soup.uvs.size(); ++i) attributes->uv.row(static_cast<Eigen::Index>(i)) = soup.uvs[i];
    attributes->uv_faces.resize(static_cast<Eigen::Index>(uv_tris.size()), 3);
    for (size_t f = 0; f < uv_tris.size(); ++f)
      for (int k = 0; k < 3; ++k) attributes->uv_faces(static_cast<Eigen::Index>(f), k) = uv_tris[f][k];
  }
  attributes->material = soup.material;
  if (!soup.texture_path.empty()) {
    try {
      attributes->texture = std::make_shared<const Image>(read_image(soup.texture_path));
    } catch (const InputError& e) {
      throw InputError(std::string(e.what()) + " (named by " + soup.texture_named_by + ")");
    }
  }
  check_attributes(*attributes, mesh.num_vertices(), mesh.F, path);
  return mesh;
}

bool is_writable_mesh_extension(const std::string& path) {
  const std::string ext = lower_extension(path);
  return ext == ".obj" || ext == ".off" || ext == ".ply";
}

// A real number that reads back as a real (never as an integer token: the readers take integer
// colour tokens as 0..255), 17 significant digits.
std::string real_token(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string r = buf;
  if (r.find_first_of(".eEn") == std::string::npos) r += ".0";
  return r;
}

// ASCII writers with 17 significant digits, so that a written map reads back bit-exact (OpenMesh's
// writers go through float).
void write_mesh(const std::string& path, const TriMesh& mesh, const SurfaceAttributes* attributes,
                const std::string& texture_file) {
  const std::string ext = lower_extension(path);
  if (!is_writable_mesh_extension(path))
    throw IOError(path + ": unsupported output extension '" + ext + "' (expected .obj, .off or .ply)");
  const fs::path target(path);
  fs::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IOError(path + ": directory " + dir.string() + " does not exist");
  static const SurfaceAttributes none;
  const SurfaceAttributes& at = attributes ? *attributes : none;
  check_attributes(at, mesh.num_vertices(), mesh.F, path + " (attributes to write)");
  const bool colour = at.has_colour(), uv = at.has_uv();
  // OBJ and OFF: alpha written only when some vertex is not opaque (`v x y z r g b` is what most
  // programs read)
  const bool opaque = !colour || at.colour.col(3).minCoeff() >= 1;
  if (ext == ".off" && uv && at.uv_faces != mesh.F)
    throw IOError(path + ": OFF cannot hold per-corner texture coordinates (a texture seam); write .obj or .ply");
  const bool texture = uv && !texture_file.empty();
  const std::string mtl_name = target.stem().string() + ".mtl";
  if (texture && ext == ".obj") {
    const std::string material = at.material.empty() ? "texture" : at.material;
    write_text_file((dir / mtl_name).string(), "# spheremorph\nnewmtl " + material + "\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nmap_Kd " +
                                                   texture_file + "\n");
  }
  write_file_atomically(path, [&](std::FILE* f) {
    const long nv = mesh.V.rows(), nf = mesh.F.rows();
    int ok = 1;
    if (ext == ".off")
      ok = std::fprintf(f, "%s%sOFF\n%ld %ld 0\n", uv ? "ST" : "", colour ? "C" : "", nv, nf) > 0;
    if (ext == ".ply") {
      std::string head = "ply\nformat ascii 1.0\ncomment spheremorph\n";
      if (texture) head += "comment TextureFile " + texture_file + "\n";
      head += "element vertex " + std::to_string(nv) + "\nproperty double x\nproperty double y\nproperty double z\n";
      if (colour) head += "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n";
      head += "element face " + std::to_string(nf) + "\nproperty list uchar int vertex_indices\n";
      if (uv) head += "property list uchar double texcoord\n";
      head += "end_header\n";
      ok = std::fputs(head.c_str(), f) >= 0;
    }
    if (ext == ".obj" && texture) ok = std::fprintf(f, "mtllib %s\n", mtl_name.c_str()) > 0;
    const char* vfmt = ext == ".obj" ? "v %.17g %.17g %.17g" : "%.17g %.17g %.17g";
    auto byte = [](double c) { return static_cast<int>(std::lround(std::clamp(c, 0.0, 1.0) * 255)); };
    for (long i = 0; i < nv && ok; ++i) {
      ok = std::fprintf(f, vfmt, mesh.V(i, 0), mesh.V(i, 1), mesh.V(i, 2)) > 0;
      if (colour && ext == ".ply")
        ok = ok && std::fprintf(f, " %d %d %d %d", byte(at.colour(i, 0)), byte(at.colour(i, 1)), byte(at.colour(i, 2)),
                                byte(at.colour(i, 3))) > 0;
      else if (colour)
        for (int c = 0; c < (opaque ? 3 : 4) && ok; ++c) ok = std::fprintf(f, " %s", real_token(at.colour(i, c)).c_str()) > 0;
      if (uv && ext == ".off") {  // per vertex (checked above): the coordinate of any corner of the vertex
        const long t = i < at.uv.rows() ? i : 0;  // uv_faces == F: the vertex's own row
        ok = ok && std::fprintf(f, " %.17g %.17g", at.uv(t, 0), at.uv(t, 1)) > 0;
      }
      ok = ok && std::fputc('\n', f) != EOF;
    }
    if (uv && ext == ".obj") {
      for (long t = 0; t < at.uv.rows() && ok; ++t) ok = std::fprintf(f, "vt %.17g %.17g\n", at.uv(t, 0), at.uv(t, 1)) > 0;
      if (texture && ok) ok = std::fprintf(f, "usemtl %s\n", (at.material.empty() ? "texture" : at.material).c_str()) > 0;
    }
    for (long k = 0; k < nf && ok; ++k) {
      if (ext == ".obj" && uv)
        ok = std::fprintf(f, "f %d/%d %d/%d %d/%d\n", mesh.F(k, 0) + 1, at.uv_faces(k, 0) + 1, mesh.F(k, 1) + 1,
                          at.uv_faces(k, 1) + 1, mesh.F(k, 2) + 1, at.uv_faces(k, 2) + 1) > 0;
      else if (ext == ".obj")
        ok = std::fprintf(f, "f %d %d %d\n", mesh.F(k, 0) + 1, mesh.F(k, 1) + 1, mesh.F(k, 2) + 1) > 0;
      else if (ext == ".ply" && uv)
        ok = std::fprintf(f, "3 %d %d %d 6 %.17g %.17g %.17g %.17g %.17g %.17g\n", mesh.F(k, 0), mesh.F(k, 1), mesh.F(k, 2),
                          at.uv(at.uv_faces(k, 0), 0), at.uv(at.uv_faces(k, 0), 1), at.uv(at.uv_faces(k, 1), 0),
                          at.uv(at.uv_faces(k, 1), 1), at.uv(at.uv_faces(k, 2), 0), at.uv(at.uv_faces(k, 2), 1)) > 0;
      else
        ok = std::fprintf(f, "3 %d %d %d\n", mesh.F(k, 0), mesh.F(k, 1), mesh.F(k, 2)) > 0;
    }
    return ok != 0;
  });
}

}  // namespace sm
