#pragma once
// What the experiment programs (sm_time_param, sm_experiment, bench_newton) share: generated test
// meshes named by a spec string, the least-squares fit behind the scaling exponents, and the load
// figure recorded beside every timing.
#include <cmath>
#include <string>
#include <vector>

#include "topology.hpp"

namespace sm {

/// A command-line number: a plain decimal (no hexadecimal, inf or nan), finite and in [lo, hi].
/// Throws std::invalid_argument "FLAG expects a number in [lo, hi], got 'VALUE'".
double parse_number_arg(const std::string& flag, const std::string& value, double lo, double hi);
/// The same for an integer in [lo, hi] ("FLAG expects an integer in ...").
long parse_integer_arg(const std::string& flag, const std::string& value, long lo, long hi);

/// True for "gen:KIND:L" specs.
bool is_generated_spec(const std::string& spec);

/// gen:icosphere:L (icosphere of level L) or gen:bumpy:L (bumpy sphere of level L, amplitude 0.3,
/// seed 7), L in 0..8, or gen:tube:S (the same bent tube, length 8, radius 0.5, bend 3 rad, whose
/// eq. 7 projection folds, with S sides and 3 S rings, about 3 S^2 vertices), S in 3..300; checked
/// like a file. Throws InputError naming the spec for a bad one.
LoadedMesh generate_mesh(const std::string& spec);

/// A file path is read and checked (load_and_check_mesh); a gen: spec is generated.
LoadedMesh load_mesh_spec(const std::string& spec);

/// The first three fields of /proc/loadavg (1, 5, 15 minutes), or "" where there is none: other
/// work on the machine inflates times, so every timed record carries it.
std::string load_average();

/// The process's peak resident set size in KiB (VmHWM of /proc/self/status) since the last
/// reset_peak_rss(), or -1 where there is none.
long peak_rss_kib();
/// Resets the peak to the current resident size where the kernel allows (/proc/self/clear_refs).
void reset_peak_rss();

/// Least squares y = intercept + slope x (on log-log data: the exponent of a power law).
struct LineFit {
  double slope = NAN, intercept = NAN, r2 = NAN;  ///< NaN when !ok
  int n = 0;            ///< points used
  bool ok = false;      ///< n >= 2 and the x values are not all equal
};
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace sm
