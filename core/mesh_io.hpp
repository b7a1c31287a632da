#pragma once
// Mesh files through OpenMesh's readers and writers: OBJ, OFF (incl. COFF), PLY, STL.
//
// Reading goes through a polygon-soup importer, so nothing is merged, dropped or repaired
// silently: what the file says is what the checks in topology.hpp see. Polygons with more than
// three corners are fan-triangulated (corner 0 with every consecutive pair).
#include <string>

#include "mesh.hpp"

namespace sm {

struct ReadInfo {
  int polygons_triangulated = 0;  ///< faces with > 3 corners that were fan-triangulated
};

/// Reads a mesh file. Throws InputError (message names the file) when the file is missing,
/// unreadable, empty, truncated, has non-finite coordinates or face indices out of range.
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
