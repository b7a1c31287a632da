#include "atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "errors.hpp"

namespace sm {

std::string temporary_path_beside(const std::string& target, const std::string& suffix) {
  static std::atomic<unsigned> counter{0};  // several outputs of one process may be in flight
  namespace fs = std::filesystem;
  const fs::path t(target);
  const std::string name = "." + t.filename().string() + ".tmp" + std::to_string(::getpid()) + "_" +
                           std::to_string(counter.fetch_add(1)) + suffix;
  return (t.parent_path() / name).string();
}

void move_into_place(const std::string& tmp, const std::string& target) {
  std::error_code ec;
  std::filesystem::rename(tmp, target, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw IOError(target + ": cannot be moved into place: " + ec.message());
  }
}

void write_file_atomically(const std::string& path, const std::function<bool(std::FILE*)>& write) {
  const std::string tmp = temporary_path_beside(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw IOError(path + ": cannot be written (" + std::strerror(errno) + ")");
  bool ok = false;
  try {
    ok = write(f);
  } catch (...) {
    std::fclose(f);
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
  ok = (std::fclose(f) == 0) && ok;
  if (!ok) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw IOError(path + ": write failed (disk full?)");
  }
  move_into_place(tmp, path);
}

void write_text_file(const std::string& path, const std::string& text) {
  write_file_atomically(path, [&](std::FILE* f) { return std::fwrite(text.data(), 1, text.size(), f) == text.size(); });
}

}  // namespace sm
