#pragma once
// Shared by the files of sm_render (not installed, not for callers): input checks. Outputs go
// through core's atomic_file.hpp (write to a temporary name, then rename into place).
#include <string>

#include "mesh.hpp"
#include "render.hpp"

namespace sm::render_detail {

/// Throws InputError unless F is non-empty with indices in range, and pos_a, pos_b are #V x 3,
/// the same size, and finite. `what` names the caller in the message.
void check_morph_input(const Faces& F, const Points& pos_a, const Points& pos_b, const std::string& what);

/// check_morph_input for a surface, and its normals, colours and coordinates either empty or one
/// finite row per vertex (colours within 0..1).
void check_surface(const MorphSurface& surface, const std::string& what);

}  // namespace sm::render_detail
