#pragma once
// Mesh files: OBJ, OFF ([ST][C][N]OFF), PLY (ascii and binary), STL (ascii and binary).
//
// The readers are strict (mesh_io.cpp says why OpenMesh's are not used): coordinates in double
// precision, declared counts checked in both directions (truncated files and data after the
// declared elements are refused), every face index checked, and nothing dropped or repaired:
// what the file says is what the checks in topology.hpp see. Polygons with more than three
// corners are fan-triangulated (corner 0 with every consecutive pair). STL has no shared
// vertices: its facet corners are merged by exact position. Coordinates must lie within 1e75
// and the mesh's extent above 1e-75 (squared areas in double precision).
#include <string>
#include <vector>

#include "attributes.hpp"
#include "mesh.hpp"

namespace sm {

struct ReadInfo {
  int polygons_triangulated = 0;  ///< faces with > 3 corners that were fan-triangulated
  /// Attributes the file has but that are not carried, each with the reason (e.g. colours on some
  /// vertices only, several texture images).
  std::vector<std::string> attribute_notes;
};

/// Reads a mesh file. Throws InputError (message names the file, the line for the text formats,
/// and the problem) when the file is missing, unreadable, empty, truncated, malformed, has data
/// after its declared elements, non-finite or out-of-scale coordinates, or face indices out of range.
/// Does not check topology: see load_and_check_mesh() in topology.hpp.
///
/// With attributes non-null the file's colours and texture coordinates are read into it as well
/// (attributes.hpp): OBJ `v x y z r g b [a]`, `vt`, `f v/vt`, `mtllib` + `usemtl` + the material's
/// `map_Kd`; [ST][C][N]OFF colours (integers 0..255 or reals 0..1) and ST coordinates; PLY
/// `red green blue [alpha]`, `texture_u texture_v` (or s t, u v) per vertex, a face list `texcoord`
/// per corner and `comment TextureFile NAME`. The texture image is decoded (read_image); a material
/// library or image that is named but missing or unreadable is an InputError naming it and where
/// it was named. Attributes that do not cover the whole surface are dropped with a note in info.
TriMesh read_mesh(const std::string& path, ReadInfo* info = nullptr, SurfaceAttributes* attributes = nullptr);

/// Writes a mesh as ASCII (format from the extension: .obj, .off, .ply) with 17 significant digits,
/// so that a sphere map read back is bit-identical. The file is written to a temporary name beside
/// the target and renamed into place only when complete, so a failure leaves no partial file.
/// Throws IOError.
///
/// With attributes (checked against the mesh): colours as OBJ `v x y z r g b [a]` or COFF (alpha
/// only when some vertex is not opaque) or PLY uchar red green blue alpha; texture coordinates as OBJ `vt` + `f v/vt` (PLY: a face list
/// texcoord; OFF cannot hold per-corner coordinates and is refused); a texture as OBJ
/// `mtllib NAME.mtl` with `map_Kd` (PLY: `comment TextureFile`), the .mtl written beside the OBJ and
/// the image referred to by texture_file, relative to the mesh's folder when it lies inside it.
void write_mesh(const std::string& path, const TriMesh& mesh, const SurfaceAttributes* attributes = nullptr,
                const std::string& texture_file = "");

/// True when the extension is one write_mesh() understands.
bool is_writable_mesh_extension(const std::string& path);

}  // namespace sm
