#include "mesh_io.hpp"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "errors.hpp"

namespace sm {
namespace {

namespace fs = std::filesystem;
using OpenMesh::EdgeHandle;
using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;
using OpenMesh::VertexHandle;

// Records what a reader hands over, without building any topology (OpenMesh's own meshes drop
// faces that would make them non-manifold; the checks must see those faces).
class SoupImporter : public OpenMesh::IO::BaseImporter {
 public:
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int>> polygons;
  std::string error;

  VertexHandle add_vertex(const OpenMesh::Vec3f& p) override {
    return add_vertex(OpenMesh::Vec3d(p[0], p[1], p[2]));
  }
  VertexHandle add_vertex(const OpenMesh::Vec3d& p) override {
    points.emplace_back(p[0], p[1], p[2]);
    return VertexHandle(static_cast<int>(points.size()) - 1);
  }
  VertexHandle add_vertex() override { return add_vertex(OpenMesh::Vec3d(0, 0, 0)); }
  HalfedgeHandle add_edge(VertexHandle, VertexHandle) override { return HalfedgeHandle(); }
  FaceHandle add_face(const VHandles& idx) override {
    std::vector<int> poly;
    poly.reserve(idx.size());
    for (const auto& h : idx) {
      if (h.idx() < 0 || h.idx() >= static_cast<int>(points.size())) {
        if (error.empty())
          error = "face " + std::to_string(polygons.size()) + " refers to vertex " +
                  std::to_string(h.idx()) + ", out of range (0.." +
                  std::to_string(static_cast<long>(points.size()) - 1) + ")";
      }
      poly.push_back(h.idx());
    }
    polygons.push_back(std::move(poly));
    return FaceHandle(static_cast<int>(polygons.size()) - 1);
  }
  FaceHandle add_face(HalfedgeHandle) override { return FaceHandle(); }
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<OpenMesh::Vec2f>&) override {}
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<OpenMesh::Vec3f>&) override {}
  void set_face_texindex(FaceHandle, int) override {}
  void set_point(VertexHandle v, const OpenMesh::Vec3f& p) override {
    if (v.idx() >= 0 && v.idx() < static_cast<int>(points.size())) points[v.idx()] = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  void set_halfedge(VertexHandle, HalfedgeHandle) override {}
  void set_normal(VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_normal(VertexHandle, const OpenMesh::Vec3d&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec4f&) override {}
  void set_texcoord(VertexHandle, const OpenMesh::Vec2f&) override {}
  void set_status(VertexHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_next(HalfedgeHandle, HalfedgeHandle) override {}
  void set_face(HalfedgeHandle, FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HalfedgeHandle, const OpenMesh::Vec2f&) override {}
  void set_texcoord(VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_texcoord(HalfedgeHandle, const OpenMesh::Vec3f&) override {}
  void set_status(HalfedgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_color(EdgeHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(EdgeHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(EdgeHandle, const OpenMesh::Vec3f&) override {}
  void set_color(EdgeHandle, const OpenMesh::Vec4f&) override {}
  void set_status(EdgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_normal(FaceHandle, const OpenMesh::Vec3f&) override {}
  void set_normal(FaceHandle, const OpenMesh::Vec3d&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec3f&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec4f&) override {}
  void set_status(FaceHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}
  size_t n_vertices() const override { return points.size(); }
  size_t n_faces() const override { return polygons.size(); }
  size_t n_edges() const override { return 0; }
};

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// OpenMesh's readers parse coordinates as float and read past the end of a truncated OFF file
// without an error. For the ASCII formats a second, light scan of the text recovers every
// coordinate in double precision (the sphere maps this program writes must read back bit-exact),
// and checks declared counts against what is really there.
struct TextScan {
  bool done = false;                  // the format was scanned; positions below are authoritative
  std::vector<Eigen::Vector3d> points;
  long declared_vertices = -1, declared_faces = -1;
  long face_lines = -1;               // OFF: non-empty lines after the vertex block
};

bool parse_double(const std::string& tok, double& out) {
  if (tok.empty()) return false;
  char* end = nullptr;
  out = std::strtod(tok.c_str(), &end);
  return end && *end == '\0';
}

[[noreturn]] void bad_vertex(const std::string& path, long line, long index, const std::string& why) {
  throw InputError(path + ": line " + std::to_string(line) + ": vertex " + std::to_string(index) + " " + why);
}

Eigen::Vector3d parse_point(const std::string& path, long lineno, long index, std::istringstream& ls) {
  Eigen::Vector3d p;
  for (int k = 0; k < 3; ++k) {
    std::string tok;
    if (!(ls >> tok)) bad_vertex(path, lineno, index, "has fewer than 3 coordinates");
    if (!parse_double(tok, p[k])) bad_vertex(path, lineno, index, "has a malformed coordinate '" + tok + "'");
    if (!std::isfinite(p[k])) bad_vertex(path, lineno, index, "has a non-finite coordinate '" + tok + "'");
  }
  return p;
}

void strip_comment(std::string& line) {
  auto hash = line.find('#');
  if (hash != std::string::npos) line.resize(hash);
}

// Reads ts.declared_vertices non-empty lines of "x y z ..." (comments after '#' ignored).
void read_vertex_block(const std::string& path, std::istream& in, long& lineno, TextScan& ts) {
  std::string line;
  while (static_cast<long>(ts.points.size()) < ts.declared_vertices && std::getline(in, line)) {
    ++lineno;
    strip_comment(line);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ls(line);
    ts.points.push_back(parse_point(path, lineno, static_cast<long>(ts.points.size()), ls));
  }
  if (static_cast<long>(ts.points.size()) < ts.declared_vertices)
    throw InputError(path + ": truncated: header declares " + std::to_string(ts.declared_vertices) + " vertices, " +
                     std::to_string(ts.points.size()) + " present");
}

TextScan scan_text(const std::string& path, const std::string& ext) {
  TextScan ts;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  long lineno = 0;
  if (ext == ".obj") {
    while (std::getline(in, line)) {
      ++lineno;
      strip_comment(line);
      std::istringstream ls(line);
      std::string tag;
      if (!(ls >> tag) || tag != "v") continue;
      ts.points.push_back(parse_point(path, lineno, static_cast<long>(ts.points.size()), ls));
    }
    ts.done = true;
  } else if (ext == ".off") {
    std::vector<std::string> header;
    std::string first;
    while (header.size() < 3 && std::getline(in, line)) {
      ++lineno;
      strip_comment(line);
      std::istringstream ls(line);
      std::string t;
      while (ls >> t) {
        if (first.empty()) {
          first = t;
          if (first.find("OFF") == std::string::npos) return ts;  // let OpenMesh judge
          if (first.find("ST") != std::string::npos || first.find('4') != std::string::npos ||
              first.find('n') != std::string::npos || first == "OFF BINARY")
            return ts;  // texture / 4D / n-D variants: OpenMesh's reading only
          continue;
        }
        header.push_back(t);
      }
    }
    if (header.size() < 2) throw InputError(path + ": truncated OFF header (expected vertex and face counts)");
    try {
      ts.declared_vertices = std::stol(header[0]);
      ts.declared_faces = std::stol(header[1]);
    } catch (...) {
      throw InputError(path + ": malformed OFF header counts '" + header[0] + " " + header[1] + "'");
    }
    if (ts.declared_vertices < 0 || ts.declared_faces < 0) throw InputError(path + ": negative counts in OFF header");
    read_vertex_block(path, in, lineno, ts);
    ts.face_lines = 0;
    while (std::getline(in, line)) {
      strip_comment(line);
      if (line.find_first_not_of(" \t\r") != std::string::npos) ++ts.face_lines;
    }
    if (ts.face_lines < ts.declared_faces)
      throw InputError(path + ": truncated: header declares " + std::to_string(ts.declared_faces) + " faces, " +
                       std::to_string(ts.face_lines) + " present");
    ts.done = true;
  } else if (ext == ".ply") {
    // ASCII PLY whose vertex element starts with x, y, z.
    bool ascii = false, in_vertex = false;
    std::vector<std::string> vprops;
    std::vector<std::string> elements;
    while (std::getline(in, line)) {
      ++lineno;
      std::istringstream ls(line);
      std::string a, b, c, d;
      ls >> a >> b >> c >> d;
      if (a == "format") ascii = (b == "ascii");
      if (a == "element") {
        elements.push_back(b);
        in_vertex = (b == "vertex");
        if (b == "vertex") ts.declared_vertices = std::atol(c.c_str());
        if (b == "face") ts.declared_faces = std::atol(c.c_str());
      }
      if (a == "property" && in_vertex) vprops.push_back(b == "list" ? "" : c);
      if (a == "end_header") break;
    }
    if (!ascii || elements.empty() || elements[0] != "vertex" || vprops.size() < 3 || vprops[0] != "x" ||
        vprops[1] != "y" || vprops[2] != "z")
      return ts;
    read_vertex_block(path, in, lineno, ts);
    ts.done = true;
  }
  return ts;
}

}  // namespace

TriMesh read_mesh(const std::string& path, ReadInfo* info) {
  const std::string ext = lower_extension(path);
  if (ext != ".obj" && ext != ".off" && ext != ".ply" && ext != ".stl")
    throw InputError(path + ": unsupported file extension '" + ext + "' (expected .obj, .off, .ply or .stl)");
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path + ": is a directory, not a mesh file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError(path + ": cannot be opened for reading");
    if (probe.peek() == std::ifstream::traits_type::eof()) throw InputError(path + ": file is empty");
  }

  const TextScan ts = scan_text(path, ext);
  SoupImporter soup;
  OpenMesh::IO::Options opt;
  bool ok;
  {
    // OpenMesh reports parse problems on its own error stream; the exception below says them.
    omerr().disable();
    omlog().disable();
    ok = OpenMesh::IO::IOManager().read(path, soup, opt);
    omerr().enable();
    omlog().enable();
  }
  if (!ok) throw InputError(path + ": could not be parsed as " + ext.substr(1) + " (malformed or truncated file)");
  if (!soup.error.empty()) throw InputError(path + ": " + soup.error);
  if (soup.points.empty()) throw InputError(path + ": contains no vertices");
  if (soup.polygons.empty()) throw InputError(path + ": contains no faces");

  if (ts.done) {
    if (ts.points.size() != soup.points.size())
      throw InputError(path + ": " + std::to_string(ts.points.size()) + " vertex records in the text but " +
                       std::to_string(soup.points.size()) + " parsed (malformed vertex line?)");
    if (ts.declared_faces >= 0 && static_cast<long>(soup.polygons.size()) < ts.declared_faces)
      throw InputError(path + ": truncated: header declares " + std::to_string(ts.declared_faces) + " faces, " +
                       std::to_string(soup.polygons.size()) + " read");
    soup.points = std::move(ts.points);
  }
  TriMesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(soup.points.size()), 3);
  for (size_t i = 0; i < soup.points.size(); ++i) {
    const Eigen::Vector3d& p = soup.points[i];
    if (!p.allFinite())
      throw InputError(path + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
    mesh.V.row(static_cast<Eigen::Index>(i)) = p;
  }
  std::vector<std::array<int, 3>> tris;
  tris.reserve(soup.polygons.size());
  int triangulated = 0;
  for (size_t f = 0; f < soup.polygons.size(); ++f) {
    const auto& poly = soup.polygons[f];
    if (poly.size() < 3)
      throw InputError(path + ": face " + std::to_string(f) + " has " + std::to_string(poly.size()) +
                       " corners (at least 3 needed)");
    if (poly.size() > 3) ++triangulated;
    for (size_t k = 1; k + 1 < poly.size(); ++k) tris.push_back({poly[0], poly[k], poly[k + 1]});
  }
  mesh.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f)
    for (int k = 0; k < 3; ++k) mesh.F(static_cast<Eigen::Index>(f), k) = tris[f][k];
  if (info) info->polygons_triangulated = triangulated;
  return mesh;
}

bool is_writable_mesh_extension(const std::string& path) {
  const std::string ext = lower_extension(path);
  return ext == ".obj" || ext == ".off" || ext == ".ply";
}

// ASCII writers with 17 significant digits, so that a written map reads back bit-exact (OpenMesh's
// writers go through float).
void write_mesh(const std::string& path, const TriMesh& mesh) {
  const std::string ext = lower_extension(path);
  if (!is_writable_mesh_extension(path))
    throw IOError(path + ": unsupported output extension '" + ext + "' (expected .obj, .off or .ply)");
  const fs::path target(path);
  fs::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IOError(path + ": directory " + dir.string() + " does not exist");
  std::random_device rd;
  const fs::path tmp = dir / ("." + target.filename().string() + ".tmp" + std::to_string(rd() % 1000000));
  {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw IOError(path + ": cannot be written (" + std::strerror(errno) + ")");
    const long nv = mesh.V.rows(), nf = mesh.F.rows();
    int ok = 1;
    if (ext == ".off") ok = std::fprintf(f, "OFF\n%ld %ld 0\n", nv, nf) > 0;
    if (ext == ".ply")
      ok = std::fprintf(f,
                        "ply\nformat ascii 1.0\ncomment spheremorph\nelement vertex %ld\nproperty double x\n"
                        "property double y\nproperty double z\nelement face %ld\nproperty list uchar int "
                        "vertex_indices\nend_header\n",
                        nv, nf) > 0;
    const char* vfmt = ext == ".obj" ? "v %.17g %.17g %.17g\n" : "%.17g %.17g %.17g\n";
    for (long i = 0; i < nv && ok; ++i) ok = std::fprintf(f, vfmt, mesh.V(i, 0), mesh.V(i, 1), mesh.V(i, 2)) > 0;
    for (long k = 0; k < nf && ok; ++k) {
      if (ext == ".obj") ok = std::fprintf(f, "f %d %d %d\n", mesh.F(k, 0) + 1, mesh.F(k, 1) + 1, mesh.F(k, 2) + 1) > 0;
      else ok = std::fprintf(f, "3 %d %d %d\n", mesh.F(k, 0), mesh.F(k, 1), mesh.F(k, 2)) > 0;
    }
    ok = (std::fclose(f) == 0) && ok;
    if (!ok) {
      fs::remove(tmp, ec);
      throw IOError(path + ": write failed (disk full?)");
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IOError(path + ": could not be moved into place: " + ec.message());
  }
}

}  // namespace sm
