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

#include "mesh.hpp"

namespace sm {

struct ReadInfo {
  int polygons_triangulated = 0;  ///< faces with > 3 corners that were fan-triangulated
};

/// Reads a mesh file. Throws InputError (message names the file, the line for the text formats,
/// and the problem) when the file is missing, unreadable, empty, truncated, malformed, has data
/// after its declared elements, non-finite or out-of-scale coordinates, or face indices out of range.
/// Does not check topology: see load_and_check_mesh() in topology.hpp.
TriMesh read_mesh(const std::string& path, ReadInfo* info = nullptr);

/// Writes a mesh as ASCII (format from the extension: .obj, .off, .ply) with 17 significant digits,
/// so that a sphere map read back is bit-identical. The file is written to a temporary name beside
/// the target and renamed into place only when complete, so a failure leaves no partial file.
/// Throws IOError.
void write_mesh(const std::string& path, const TriMesh& mesh);

/// True when the extension is one write_mesh() understands.
bool is_writable_mesh_extension(const std::string& path);

}  // namespace sm
