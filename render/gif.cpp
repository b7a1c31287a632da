// Animated GIF of the rendered frames through ImageMagick's `convert`, run as a separate program
// (posix_spawnp, no shell, so paths need no quoting). Its output goes to a log file beside the
// GIF so a failure can be reported with ImageMagick's own message; the GIF is written under a
// temporary name and renamed into place only when convert succeeded and wrote a GIF.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>
#include <vector>

#include "atomic_file.hpp"
#include "errors.hpp"
#include "render.hpp"
#include "render_internal.hpp"

extern char** environ;

namespace sm {
namespace {

namespace fs = std::filesystem;

// frame_NNNN.png files of dir, in frame-number order.
std::vector<fs::path> list_frames(const std::string& dir) {
  std::vector<std::pair<long, fs::path>> found;
  try {
    for (const auto& entry : fs::directory_iterator(dir)) {
      const std::string name = entry.path().filename().string();
      if (name.size() < 11 || name.compare(0, 6, "frame_") != 0 || name.compare(name.size() - 4, 4, ".png") != 0) continue;
      const std::string digits = name.substr(6, name.size() - 10);
      if (digits.size() > 9 || !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) continue;
      found.emplace_back(std::stol(digits), entry.path());
    }
  } catch (const fs::filesystem_error& e) {
    throw InputError(dir + ": cannot list the frames directory: " + e.what());
  }
  std::sort(found.begin(), found.end());
  std::vector<fs::path> frames;
  for (auto& f : found) frames.push_back(std::move(f.second));
  return frames;
}

std::string read_tail(const std::string& path, size_t max_chars) {
  std::ifstream in(path, std::ios::binary);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s.size() > max_chars ? "..." + s.substr(s.size() - max_chars) : s;
}

}  // namespace

void make_gif(const std::string& frames_dir, const std::string& gif_path, int delay_centiseconds) {
  if (delay_centiseconds < 0) throw InputError("make_gif: delay must be >= 0 centiseconds");
  const std::vector<fs::path> frames = list_frames(frames_dir);
  if (frames.empty()) throw InputError(frames_dir + ": no frame_NNNN.png files to make a GIF of");
  fs::path dir = fs::path(gif_path).parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IOError(gif_path + ": directory " + dir.string() + " does not exist");

  const std::string tmp = temporary_path_beside(gif_path, ".gif");
  const std::string log = tmp + ".log";
  std::vector<std::string> args = {"convert", "-delay", std::to_string(delay_centiseconds), "-loop", "0"};
  for (const auto& f : frames) args.push_back(f.string());
  args.push_back("gif:" + tmp);  // explicit format: the temporary name's suffix must not decide it
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = 0;
  const int spawn_error = posix_spawnp(&pid, "convert", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  auto clean = [&] {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    fs::remove(log, ignored);
  };
  if (spawn_error != 0) {
    clean();
    if (spawn_error == ENOENT)
      throw IOError(gif_path + ": ImageMagick's `convert` was not found on PATH; install ImageMagick "
                    "(Debian/Ubuntu: apt-get install imagemagick) or skip the GIF");
    throw IOError(gif_path + ": could not run ImageMagick's `convert`: " + std::strerror(spawn_error));
  }
  int status = 0;
  pid_t waited = -1;
  while ((waited = waitpid(pid, &status, 0)) < 0 && errno == EINTR) {
  }
  const std::string output = read_tail(log, 600);
  const bool exited_ok = waited == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0;
  char magic[4] = {};
  if (exited_ok) {
    std::ifstream in(tmp, std::ios::binary);
    in.read(magic, sizeof magic);
  }
  if (!exited_ok || std::memcmp(magic, "GIF8", 4) != 0) {
    clean();
    std::string why = !WIFEXITED(status) ? "was killed by signal " + std::to_string(WTERMSIG(status))
                      : !exited_ok       ? "failed (exit status " + std::to_string(WEXITSTATUS(status)) + ")"
                                         : "did not write a GIF";
    // Exit status 127 from a spawned program means the exec itself found nothing to run.
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
      why += "; ImageMagick is probably not installed (Debian/Ubuntu: apt-get install imagemagick)";
    throw IOError(gif_path + ": ImageMagick's `convert` " + why + (output.empty() ? "" : ": " + output));
  }
  std::error_code ignored;
  fs::remove(log, ignored);
  move_into_place(tmp, gif_path);
}

}  // namespace sm
