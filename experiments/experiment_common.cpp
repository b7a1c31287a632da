#include "experiment_common.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "backend_options.hpp"
#include "errors.hpp"
#include "shapes.hpp"

namespace sm {

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  if (!(in >> a >> b >> c)) return "";
  return a + " " + b + " " + c;
}

long peak_rss_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

void reset_peak_rss() {
  std::ofstream out("/proc/self/clear_refs");
  if (out) out << "5";
}

bool is_generated_spec(const std::string& spec) { return spec.rfind("gen:", 0) == 0; }

double parse_number_arg(const std::string& flag, const std::string& value, double lo, double hi) {
  double v = 0;
  if (!parse_decimal(value, &v) || v < lo || v > hi)
    throw std::invalid_argument(flag + " expects a number in " + BackendOptionReader::interval(lo, hi) + ", got '" +
                                value + "'");
  return v;
}

long parse_integer_arg(const std::string& flag, const std::string& value, long lo, long hi) {
  const bool digits = !value.empty() && value.size() <= 18 &&
                      value.find_first_not_of("0123456789", value[0] == '-' || value[0] == '+' ? 1 : 0) ==
                          std::string::npos &&
                      value.find_first_of("0123456789") != std::string::npos;
  const long v = digits ? std::stol(value) : 0;
  if (!digits || v < lo || v > hi)
    throw std::invalid_argument(flag + " expects an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                "], got '" + value + "'");
  return v;
}

LoadedMesh generate_mesh(const std::string& spec) {
  const auto colon = spec.find(':', 4);
  const std::string kind = colon == std::string::npos ? "" : spec.substr(4, colon - 4);
  const std::string ls = colon == std::string::npos ? "" : spec.substr(colon + 1);
  const bool tube = kind == "tube";
  int level = -1;
  if (!ls.empty() && ls.size() <= 3 && std::all_of(ls.begin(), ls.end(), [](unsigned char c) { return std::isdigit(c); }))
    level = std::stoi(ls);
  const bool in_range = tube ? level >= 3 && level <= 300 : level >= 0 && level <= 8;
  if (!is_generated_spec(spec) || !in_range || (kind != "icosphere" && kind != "bumpy" && !tube))
    throw InputError(spec + ": expected gen:icosphere:L or gen:bumpy:L (L in 0..8), or gen:tube:S (S in 3..300)");
  LoadedMesh lm;
  if (kind == "icosphere") lm.mesh = shapes::icosphere(level);
  else if (kind == "bumpy") lm.mesh = shapes::bumpy_sphere(level, 0.3, 7u);
  else lm.mesh = shapes::bent_tube(3 * level, level, 8.0, 0.5, 3.0);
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
