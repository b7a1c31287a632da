// Throughput of the morph renderer (render_morph_frames) through OSMesa on this machine's CPUs.
//
// Cases (at 1024 x 1024, the size the performance target names, and at 512 x 512, the renderer's
// default; 30 frames from t = 0 to 1):
//   icosphere6_bumpy: icosphere(6) (40962 V, 81920 F) -> bumpy_sphere(6, 0.25) (same faces);
//   tube_100k:        bent_tube(250, 200) straight -> bent by pi (50002 V, 100000 F);
//   nefertiti_sphere: the real mesh nefertiti-49971 (~100k F) -> its central projection (eq. 7)
//                     scaled to the mesh's size; skipped with a message when the shared meshes
//                     are absent.
// each with 4x MSAA and without (the renderer's automatic default, samples = -1, picks 4x up to
// 512 x 512 and none above). Per case the record holds the
// per-frame times of draw (draw calls + glFinish, after which OSMesa has copied the image into our
// buffer: this is the "readback") and of PNG (libpng encode, write, rename; on the renderer's
// worker thread, overlapping the next frame's draw), and two frame rates: fps_with_png = frames /
// wall time of the whole frame loop (draw, readback, flip, PNG: what a caller gets) and
// fps_without_png = frames / summed draw time. Context creation, shader compilation and vertex
// upload are reported separately (time_setup_s) and are in neither rate.
// Each configuration runs --repeats times and the fastest run (least time_s) is recorded with the
// others' fps listed: on a shared machine the slower runs measure the other users. cpu_s_per_frame
// is the process CPU time (all llvmpipe threads) of the whole call, setup included, per frame: the
// work a frame costs, independent of how many cores were free.
//
//   bench_render [--out results/bench_render.json] [--size 1024 512] [--frames 30] [--repeats 2] [--work DIR]
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <time.h>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include "revision.hpp"
#include "mesh_io.hpp"
#include "pipeline.hpp"
#include "render.hpp"
#include "shapes.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string first_line_with(const std::string& path, const std::string& key) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(key, 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  return "";
}

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::vector<double> load_average() {
  double l[3] = {0, 0, 0};
  if (getloadavg(l, 3) != 3) return {};
  return {l[0], l[1], l[2]};
}

json identity() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  char date[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  const char* lp = std::getenv("LP_NUM_THREADS");
  return {{"revision", sm::git_revision()},
          {"host", host},
          {"date", date},
          {"cpu", first_line_with("/proc/cpuinfo", "model name")},
          {"hardware_threads", std::thread::hardware_concurrency()},
          {"LP_NUM_THREADS", lp ? lp : ""},
          {"compiler", std::string("g++ ") + __VERSION__}};
}

struct Case {
  std::string name, description;
  sm::Faces F;
  sm::Points A, B;
};

// A checker image of size x size pixels in two colours (cells of 64 pixels).
std::shared_ptr<const sm::Image> checker(int size, std::array<std::uint8_t, 3> c0, std::array<std::uint8_t, 3> c1) {
  auto img = std::make_shared<sm::Image>();
  img->width = img->height = size;
  img->rgba.resize(static_cast<size_t>(size) * size * 4);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const auto& c = ((x / 64 + y / 64) % 2) ? c1 : c0;
      std::uint8_t* p = img->rgba.data() + (static_cast<size_t>(y) * size + x) * 4;
      p[0] = c[0], p[1] = c[1], p[2] = c[2], p[3] = 255;
    }
  return img;
}

// The case with both shapes textured (the costlier look: two texture samples per fragment):
// coordinates from each shape's positions (x, y over its bounding box, 4 repeats), 1024^2 checkers.
sm::MorphSurface textured(const Case& c) {
  sm::MorphSurface s;
  s.F = c.F, s.pos_a = c.A, s.pos_b = c.B;
  auto uv = [](const sm::Points& P) {
    const Eigen::RowVector3d lo = P.colwise().minCoeff(), span = P.colwise().maxCoeff() - lo;
    sm::TexCoords t(P.rows(), 2);
    for (Eigen::Index i = 0; i < P.rows(); ++i)
      t.row(i) << 4 * (P(i, 0) - lo.x()) / span.x(), 4 * (P(i, 1) - lo.y()) / span.y();
    return t;
  };
  s.uv_a = uv(c.A), s.uv_b = uv(c.B);
  s.texture_a = checker(1024, {230, 60, 50}, {250, 230, 80});
  s.texture_b = checker(1024, {40, 90, 200}, {220, 220, 230});
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Morph renderer throughput through OSMesa"};
  std::string out = "results/bench_render.json", work;
  std::vector<int> sizes = {1024, 512};
  int frames = 30, repeats = 2;
  bool with_textures = false;
  app.add_option("--out", out, "JSON record to write");
  app.add_option("--size", sizes, "frame width and height in pixels (several: one set of runs each)");
  app.add_option("--frames", frames, "frames per run");
  app.add_option("--repeats", repeats, "runs per configuration (the fastest is recorded)")->check(CLI::Range(1, 1000));
  app.add_flag("--textured", with_textures, "also run every case with both shapes textured (1024^2 checker images)");
  app.add_option("--work", work, "directory for the frames (default: a temporary one, removed afterwards)");
  CLI11_PARSE(app, argc, argv);
  try {
    sm::check_output_file(out);  // before the work, not after it
  } catch (const std::exception& e) {
    std::cerr << "bench_render: " << e.what() << "\n";
    return 4;
  }

  std::vector<Case> cases;
  {
    const sm::TriMesh a = sm::shapes::icosphere(6), b = sm::shapes::bumpy_sphere(6, 0.25, 1);
    cases.push_back({"icosphere6_bumpy", "icosphere(6) -> bumpy_sphere(6, 0.25, seed 1)", a.F, a.V, b.V});
  }
  {
    const sm::TriMesh a = sm::shapes::bent_tube(250, 200, 4.0, 0.4, 0.0);
    const sm::TriMesh b = sm::shapes::bent_tube(250, 200, 4.0, 0.4, M_PI);
    cases.push_back({"tube_100k", "bent_tube(250, 200, 4, 0.4): straight -> bent by pi", a.F, a.V, b.V});
  }
  const fs::path mesh_dir = fs::path(SM_SOURCE_DIR) / ".." / "shared" / "data" / "meshes";
  const fs::path nefertiti = mesh_dir / "nefertiti-49971.obj";
  if (fs::exists(nefertiti)) {
    sm::TriMesh m = sm::read_mesh(nefertiti.string());
    const Eigen::Vector3d c = sm::surface_centroid(m);
    const double r = std::sqrt((m.V.rowwise() - c.transpose()).rowwise().squaredNorm().mean());
    sm::Points S = sm::central_projection(m, c) * r;
    S.rowwise() += c.transpose();
    cases.push_back({"nefertiti_sphere", "nefertiti-49971 -> its central projection (eq. 7), radius = RMS distance to the centroid",
                     m.F, m.V, S});
  } else {
    std::cerr << "bench_render: SKIPPING nefertiti_sphere: " << nefertiti << " not found\n";
  }

  const bool own_work = work.empty();
  const fs::path work_dir = own_work ? fs::temp_directory_path() / ("sm_bench_render_" + std::to_string(::getpid())) : fs::path(work);
  json record = {{"identity", identity()}, {"frames", frames}, {"repeats", repeats}, {"runs", json::array()}};
  record["load_average_before"] = load_average();
  for (const int size : sizes)
  for (const Case& c : cases)
  for (const bool look : with_textures ? std::vector<bool>{false, true} : std::vector<bool>{false}) {
    const sm::MorphSurface surface = look ? textured(c) : sm::MorphSurface{c.F, c.A, c.B, {}, {}, {}, {}, {}, {}, {}, {}};
    for (const int samples : {4, 0}) {
      sm::RenderOptions o;
      o.width = o.height = size;
      o.frames = frames;
      o.samples = samples;
      const fs::path dir = work_dir / (c.name + (look ? "_textured_" : "_") + std::to_string(size) + "_s" + std::to_string(samples));
      sm::RenderStats st;
      double cpu_s = 0;
      json all_fps = json::array();
      for (int rep = 0; rep < repeats; ++rep) {
        sm::RenderStats s;
        const double cpu0 = cpu_seconds();
        try {
          s = sm::render_morph_frames(surface, dir.string(), o);
        } catch (const std::exception& e) {
          std::cerr << "bench_render: " << c.name << ": " << e.what() << "\n";
          return 1;
        }
        const double cpu = cpu_seconds() - cpu0;
        all_fps.push_back(s.fps);
        if (rep == 0 || s.time_s < st.time_s) st = s, cpu_s = cpu;
      }
      std::uintmax_t png_bytes = 0;
      for (const auto& e : fs::directory_iterator(dir)) png_bytes += fs::file_size(e.path());
      json run = {{"case", c.name},
                  {"description", c.description},
                  {"look", look ? "both shapes textured (1024^2 checkers, mixed by t)" : "plain colour"},
                  {"V", c.A.rows()},
                  {"F", c.F.rows()},
                  {"width", size},
                  {"height", size},
                  {"samples", st.samples},
                  {"frames", st.frames},
                  {"gl_renderer", st.gl_renderer},
                  {"gl_version", st.gl_version},
                  {"time_setup_s", st.time_setup_s},
                  {"time_s", st.time_s},
                  {"ms_per_frame_draw", 1e3 * st.time_draw_s / st.frames},
                  {"ms_per_frame_png", 1e3 * st.time_png_s / st.frames},
                  {"ms_per_frame_total", 1e3 * st.time_s / st.frames},
                  {"fps_with_png", st.fps},
                  {"fps_without_png", st.frames / st.time_draw_s},
                  {"png_bytes_per_frame", static_cast<double>(png_bytes) / st.frames},
                  {"cpu_s_per_frame", cpu_s / st.frames},
                  {"fps_with_png_all_runs", all_fps},
                  {"load_average_after", load_average()}};
      std::printf("%4d^2 %-18s %s F=%6ld samples=%d  draw %6.1f ms  png %6.1f ms  -> %5.2f fps with PNG, %5.2f fps without, %.3f cpu s/frame [%s]\n",
                  size, c.name.c_str(), look ? "textured" : "plain   ", static_cast<long>(c.F.rows()), st.samples, run["ms_per_frame_draw"].get<double>(),
                  run["ms_per_frame_png"].get<double>(), st.fps, run["fps_without_png"].get<double>(),
                  cpu_s / st.frames, st.gl_renderer.c_str());
      std::fflush(stdout);
      record["runs"].push_back(run);
    }
  }
  if (own_work) fs::remove_all(work_dir);
  try {
    sm::write_json_file(out, record);
  } catch (const std::exception& e) {
    std::cerr << "bench_render: " << e.what() << "\n";
    return 4;
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
