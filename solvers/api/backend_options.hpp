#pragma once
// Reading a back-end's KEY=VALUE options (SolverOptions::backend_options) against what it declares:
// every value is parsed and range-checked with a message naming the back-end, the key and the
// allowed values; every option in effect is recorded (SolverSummary::options_used); a key that the
// back-end never asked for is refused, so a mistyped option or one that does not apply to the
// chosen algorithm cannot be silently ignored.
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace sm {

/// Throws std::invalid_argument naming the back-end and the key when a key occurs twice in given
/// (which of two values was meant cannot be known).
void refuse_repeated_options(const std::string& backend, const std::vector<std::pair<std::string, std::string>>& given);

/// True for a plain decimal number: [+-] digits [. digits] [e [+-] digits], at least one digit in
/// the mantissa, nothing before or after (no hexadecimal, inf, nan or spaces, which strtod takes).
bool is_decimal_number(const std::string& s);

/// A plain decimal number (is_decimal_number) as a finite double: true and *out set, or false
/// (not decimal, or beyond double's range; a value below the smallest double is rounded, not refused).
bool parse_decimal(const std::string& s, double* out);

class BackendOptionReader {
 public:
  /// backend: the name used in messages ("nlopt: option ..."). A key given twice is refused
  /// (refuse_repeated_options).
  BackendOptionReader(std::string backend, const std::vector<std::pair<std::string, std::string>>& given);

  /// A number in [lo, hi] (default dflt when not given); recorded.
  double number(const std::string& key, double dflt, double lo, double hi);
  /// An integer in [lo, hi]; recorded.
  long integer(const std::string& key, long dflt, long lo, long hi);
  /// One of the allowed words; recorded.
  std::string choice(const std::string& key, const std::string& dflt, std::initializer_list<const char*> allowed);
  /// "auto" (or not given) gives nullopt, else a number in [lo, hi]. Not recorded: the caller
  /// records the resolved value with record().
  std::optional<double> number_or_auto(const std::string& key, double lo, double hi);
  /// True when the caller gave the key.
  bool given(const std::string& key) const { return given_.count(key) > 0; }

  /// Records a value in effect (derived values, or a resolved "auto").
  void record(const std::string& key, const std::string& value);
  void record(const std::string& key, double value);

  /// Throws std::invalid_argument for any given key that was never read. context (e.g.
  /// "algorithm slsqp") is named in the message.
  void finish(const std::string& context = "") const;

  const std::vector<std::pair<std::string, std::string>>& used() const { return used_; }

  /// The formatting of recorded numbers (6 significant digits).
  static std::string format(double v);
  /// "[lo, hi]" for messages; an end that is the double next to a printable number (the open
  /// bound of std::nextafter(0, inf)) is shown open, "(0, 1]".
  static std::string interval(double lo, double hi);

 private:
  const std::string* lookup(const std::string& key);
  std::string backend_;
  std::map<std::string, std::string> given_;
  std::set<std::string> read_;
  std::vector<std::pair<std::string, std::string>> used_;
};

}  // namespace sm
