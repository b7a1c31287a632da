#pragma once
// Atomic output files: everything the project writes (meshes, stats and experiment records, frames,
// glTF, GIF, tables) goes to a temporary name beside its target and is renamed into place only once
// it is complete, so that a failed write leaves an existing file as it was and a reader never sees
// half a file. One implementation, in core so that the renderer and the mesh writer share it.
#include <cstdio>
#include <functional>
#include <string>

namespace sm {

/// A hidden name beside target (same directory, so rename() is atomic), unique per process and
/// call: ".NAME.tmpPID_N" + suffix.
std::string temporary_path_beside(const std::string& target, const std::string& suffix = "");

/// Renames tmp onto target; on failure removes tmp and throws IOError "TARGET: cannot be moved into
/// place: REASON".
void move_into_place(const std::string& tmp, const std::string& target);

/// Opens a temporary file beside path (binary), lets write fill it (false: a write failed; it may
/// also throw), closes it (the final flush counts: a full disk shows before the rename) and moves it
/// into place. On any failure the temporary file is removed, an existing path is left as it was,
/// and IOError names path.
void write_file_atomically(const std::string& path, const std::function<bool(std::FILE*)>& write);

/// write_file_atomically of the bytes of text (any bytes: the file is binary, as the glTF writer
/// needs). Throws IOError.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace sm
