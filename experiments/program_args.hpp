#pragma once
// CLI11 for the experiment programs with their own usage texts: `--help` prints the usage, a
// refusal prints "PROGRAM: message" and the usage (exit 1), as every program here has always done.
#include <CLI/CLI.hpp>
#include <iostream>
#include <string>

namespace sm {

/// The program's usage and name, for --help and for every refusal.
struct ProgramUsage {
  const char* program;
  const char* usage;
  /// Prints "PROGRAM: msg" and the usage to stderr; returns 1 (the usage-error exit code).
  int error(const std::string& msg) const {
    std::cerr << program << ": " << msg << "\n" << usage;
    return 1;
  }
};

/// An App whose -h/--help prints u.usage (CLI11's own help is off).
inline void use_own_usage(CLI::App& app) {
  app.set_help_flag();
  app.add_flag_callback("-h,--help", [] { throw CLI::CallForHelp(); });
}

/// Parses argv; returns -1 when parsed, else the exit code (0 after --help, 1 after a refusal).
inline int parse_arguments(CLI::App& app, int argc, char** argv, const ProgramUsage& u) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << u.usage;
    return 0;
  } catch (const CLI::ParseError& e) {
    return u.error(e.what());
  }
  return -1;
}

}  // namespace sm
