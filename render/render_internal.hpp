#pragma once
// Shared by the files of sm_render (not installed, not for callers): input checks and the
// write-to-temporary-then-rename step every output goes through.
#include <string>

#include "mesh.hpp"

namespace sm::render_detail {

/// Throws InputError unless F is non-empty with indices in range, and pos_a, pos_b are #V x 3,
/// the same size, and finite. `what` names the caller in the message.
void check_morph_input(const Faces& F, const Points& pos_a, const Points& pos_b, const std::string& what);

/// A hidden name beside `target` (same directory, so rename() is atomic), unique per call.
std::string temporary_path_beside(const std::string& target, const std::string& suffix = "");

/// Renames tmp onto target; on failure removes tmp and throws IOError naming target.
void move_into_place(const std::string& tmp, const std::string& target);

}  // namespace sm::render_detail
