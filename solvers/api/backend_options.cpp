#include "backend_options.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace sm {

BackendOptionReader::BackendOptionReader(std::string backend,
                                         const std::vector<std::pair<std::string, std::string>>& given)
    : backend_(std::move(backend)) {
  for (const auto& [k, v] : given) given_[k] = v;
}

std::string BackendOptionReader::format(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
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
  size_t pos = 0;
  double d = 0;
  try {
    d = std::stod(*v, &pos);
  } catch (const std::exception&) {
    pos = 0;
  }
  if (pos == 0 || pos != v->size() || !std::isfinite(d) || d < lo || d > hi)
    throw std::invalid_argument(backend_ + ": option " + key + "=" + *v + " is not a number in [" + format(lo) + ", " +
                                format(hi) + "]");
  return d;
}

double BackendOptionReader::number(const std::string& key, double dflt, double lo, double hi) {
  if (given(key) && given_.at(key) == "auto")
    throw std::invalid_argument(backend_ + ": option " + key + " takes a number in [" + format(lo) + ", " + format(hi) +
                                "], not auto");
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
