#include "experiment_common.hpp"

#include <algorithm>
#include <cctype>

#include "errors.hpp"
#include "shapes.hpp"

namespace sm {

bool is_generated_spec(const std::string& spec) { return spec.rfind("gen:", 0) == 0; }

LoadedMesh generate_mesh(const std::string& spec) {
  const auto colon = spec.find(':', 4);
  const std::string kind = colon == std::string::npos ? "" : spec.substr(4, colon - 4);
  const std::string ls = colon == std::string::npos ? "" : spec.substr(colon + 1);
  int level = -1;
  if (!ls.empty() && ls.size() < 3 && std::all_of(ls.begin(), ls.end(), [](unsigned char c) { return std::isdigit(c); }))
    level = std::stoi(ls);
  if (!is_generated_spec(spec) || level < 0 || level > 8 || (kind != "icosphere" && kind != "bumpy"))
    throw InputError(spec + ": expected gen:icosphere:L or gen:bumpy:L, L in 0..8");
  LoadedMesh lm;
  lm.mesh = kind == "icosphere" ? shapes::icosphere(level) : shapes::bumpy_sphere(level, 0.3, 7u);
  check_mesh_or_throw(lm.mesh, spec, &lm.topology, &lm.reoriented_faces);
  return lm;
}

LoadedMesh load_mesh_spec(const std::string& spec) {
  return is_generated_spec(spec) ? generate_mesh(spec) : load_and_check_mesh(spec);
}

LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y) {
  LineFit f;
  f.n = static_cast<int>(std::min(x.size(), y.size()));
  if (f.n < 2) return f;
  double mx = 0, my = 0;
  for (int i = 0; i < f.n; ++i) mx += x[i], my += y[i];
  mx /= f.n, my /= f.n;
  double sxx = 0, sxy = 0, syy = 0;
  for (int i = 0; i < f.n; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (sxx <= 0) return f;
  f.ok = true;
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  f.r2 = syy > 0 ? (sxy * sxy) / (sxx * syy) : 1.0;
  return f;
}

}  // namespace sm
