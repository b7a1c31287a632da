#include "backend_options.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace sm {

void refuse_repeated_options(const std::string& backend,
                             const std::vector<std::pair<std::string, std::string>>& given) {
  std::map<std::string, std::string> seen;
  for (const auto& [k, v] : given) {
    auto [it, fresh] = seen.emplace(k, v);
    if (!fresh)
      throw std::invalid_argument(backend + ": option " + k + " given twice (" + it->second + ", " + v + ")");
  }
}

bool is_decimal_number(const std::string& s) {
  size_t i = 0, digits = 0;
  auto run = [&] {
    size_t n = 0;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i, ++n;
    return n;
  };
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
  digits += run();
  if (i < s.size() && s[i] == '.') ++i, digits += run();
  if (digits == 0) return false;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    if (run() == 0) return false;
  }
  return i == s.size();
}

bool parse_decimal(const std::string& s, double* out) {
  if (!is_decimal_number(s)) return false;
  const double v = std::strtod(s.c_str(), nullptr);  // ERANGE on underflow gives the rounded value
  if (!std::isfinite(v)) return false;
  *out = v;
  return true;
}

BackendOptionReader::BackendOptionReader(std::string backend,
                                         const std::vector<std::pair<std::string, std::string>>& given)
    : backend_(std::move(backend)) {
  refuse_repeated_options(backend_, given);
  for (const auto& [k, v] : given) given_[k] = v;
}

std::string BackendOptionReader::format(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

namespace {
// A number that the 6-digit format shows exactly (0, 1, 0.5, 1e-300; not a subnormal).
bool prints_exactly(double v) {
  return (v == 0 || std::isnormal(v)) && std::strtod(BackendOptionReader::format(v).c_str(), nullptr) == v;
}
// True when bound is the double next to a number that prints exactly ("above(0)", "below(1)"): the
// interval is open there, and the message shows "(0" rather than "[4.94066e-324".
bool open_at(double bound, double toward) {
  return !prints_exactly(bound) && prints_exactly(std::nextafter(bound, toward));
}
}  // namespace

std::string BackendOptionReader::interval(double lo, double hi) {
  const double inf = std::numeric_limits<double>::infinity();
  const bool lo_open = open_at(lo, -inf), hi_open = open_at(hi, inf);
  return (lo_open ? "(" : "[") + format(lo_open ? std::nextafter(lo, -inf) : lo) + ", " +
         format(hi_open ? std::nextafter(hi, inf) : hi) + (hi_open ? ")" : "]");
}

const std::string* BackendOptionReader::lookup(const std::string& key) {
  read_.insert(key);
  auto it = given_.find(key);
  return it == given_.end() ? nullptr : &it->second;
}

void BackendOptionReader::record(const std::string& key, const std::string& value) { used_.emplace_back(key, value); }
void BackendOptionReader::record(const std::string& key, double value) { record(key, format(value)); }

std::optional<double> BackendOptionReader::number_or_auto(const std::string& key, double lo, double hi) {
  const std::string* v = lookup(key);
  if (!v || *v == "auto") return std::nullopt;
  double d = 0;
  if (!parse_decimal(*v, &d) || d < lo || d > hi)
    throw std::invalid_argument(backend_ + ": option " + key + "=" + *v + " is not a number in " + interval(lo, hi));
  return d;
}

double BackendOptionReader::number(const std::string& key, double dflt, double lo, double hi) {
  if (given(key) && given_.at(key) == "auto")
    throw std::invalid_argument(backend_ + ": option " + key + " takes a number in " + interval(lo, hi) + ", not auto");
  const double d = number_or_auto(key, lo, hi).value_or(dflt);
  record(key, d);
  return d;
}

long BackendOptionReader::integer(const std::string& key, long dflt, long lo, long hi) {
  const double d = number(key, static_cast<double>(dflt), static_cast<double>(lo), static_cast<double>(hi));
  if (d != std::floor(d)) throw std::invalid_argument(backend_ + ": option " + key + " must be an integer");
  used_.back().second = std::to_string(static_cast<long>(d));
  return static_cast<long>(d);
}

std::string BackendOptionReader::choice(const std::string& key, const std::string& dflt,
                                        std::initializer_list<const char*> allowed) {
  const std::string* v = lookup(key);
  const std::string value = v ? *v : dflt;
  std::string list;
  for (const char* a : allowed) {
    if (value == a) {
      record(key, value);
      return value;
    }
    list += (list.empty() ? "" : ", ") + std::string(a);
  }
  throw std::invalid_argument(backend_ + ": option " + key + " must be one of " + list + ", not " + value);
}

void BackendOptionReader::finish(const std::string& context) const {
  for (const auto& [k, v] : given_)
    if (!read_.count(k))
      throw std::invalid_argument(backend_ + ": unknown option '" + k + "'" +
                                  (context.empty() ? "" : " (or it does not apply to " + context + ")"));
}

}  // namespace sm
