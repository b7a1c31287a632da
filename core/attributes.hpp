#pragma once
// What a mesh file carries besides positions: per-vertex colours and texture coordinates with their
// image, read by read_mesh() (mesh_io.hpp), carried through the overlay onto the merged mesh
// (overlay.hpp: carry_attributes), rendered and exported (render.hpp) and written back
// (write_mesh).
//
// Texture coordinates are per corner: uv_faces(f, k) indexes the uv row of corner k of face f, so a
// seam (one vertex with different coordinates in different faces) is represented as it is in an
// OBJ file. Formats with per-vertex coordinates (PLY texture_u/texture_v, OFF's ST) give
// uv_faces = F. Coordinates follow the OBJ convention: (0, 0) is the image's lower left corner,
// outside [0, 1] the image repeats.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mesh.hpp"

namespace sm {

using Colours = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;  ///< RGBA, each 0..1
using TexCoords = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

/// An 8-bit RGBA image, top row first.
struct Image {
  std::string path;  ///< the file it was read from
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  ///< width * height * 4 bytes
  bool empty() const { return width == 0 || height == 0; }
};

/// Reads a PNG, JPEG, BMP or TGA image (stb_image). Throws InputError naming the file and why
/// (missing, unreadable, not an image, corrupt) when it cannot be decoded.
Image read_image(const std::string& path);

/// The checks of read_image from the image's header only (size and format, no decoding).
void check_image(const std::string& path);

/// Bilinear sample with wrap-around at texture coordinates (u, v) (OBJ convention, v up): RGBA 0..1.
Eigen::Vector4d sample_image(const Image& image, double u, double v);

struct SurfaceAttributes {
  Colours colour;        ///< #V x 4 per-vertex colours, or empty
  TexCoords uv;          ///< texture coordinates, indexed by uv_faces
  Faces uv_faces;        ///< #F x 3 per-corner rows of uv, or empty (no texture coordinates)
  std::string material;  ///< the material's name (OBJ usemtl), when one was read
  /// The image the coordinates refer to (OBJ map_Kd, PLY TextureFile), or null. Shared: the merged
  /// mesh's attributes refer to the input's image rather than copying it.
  std::shared_ptr<const Image> texture;

  bool has_colour() const { return colour.rows() > 0; }
  bool has_uv() const { return uv_faces.rows() > 0; }
  bool has_texture() const { return has_uv() && texture && !texture->empty(); }
  bool empty() const { return !has_colour() && !has_uv(); }
  /// One line for messages and `info`: "colours, texture coordinates (1234 distinct, seams), texture 512 x 512 (file)".
  std::string describe() const;
};

/// Throws InputError (named by `what`) unless the attributes fit a mesh with num_vertices vertices
/// and faces F: colour rows = #V and finite in 0..1, uv_faces #F x 3 with rows in range, uv finite.
void check_attributes(const SurfaceAttributes& attributes, int num_vertices, const Faces& F, const std::string& what);

/// The surface colour at corner k of face f (texture sample times vertex colour, whichever exist;
/// white when neither).
Eigen::Vector4d corner_colour(const SurfaceAttributes& attributes, const Faces& F, int f, int k);

/// Texture coordinates given per corner (#F*3 rows, row 3 f + k for corner k of face f) as a table
/// of distinct rows (exactly equal rows merged, first-seen order) and the #F x 3 per-corner index.
void index_corner_uv(const TexCoords& corner_uv, TexCoords& uv, Faces& uv_faces);

/// A mesh whose vertices are split where their corners carry different values of some per-corner
/// attribute (texture seams): the form GPUs and glTF need, one attribute value per vertex.
struct SplitMesh {
  Faces F;                  ///< faces on the split vertices
  std::vector<int> source;  ///< per split vertex: the original vertex
  std::vector<int> corner;  ///< per split vertex: one corner (3 f + k) of the original faces it stands for, -1 for a vertex of no face
};

/// Splits the vertices of F wherever two corners of one vertex have different key rows
/// (keys: #F*3 rows, row 3 f + k for corner k of face f; compared exactly). keys with 0 columns
/// or 0 rows: no split (source = identity). Vertices of no face are kept (after the split ones).
SplitMesh split_vertices(const Faces& F, int num_vertices, const Eigen::MatrixXd& corner_keys);

}  // namespace sm
