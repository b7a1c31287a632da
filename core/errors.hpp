#pragma once
// Exception hierarchy of the library (after pmp-library): the library throws, never prints or
// exits; the command-line program maps these to messages and exit codes.
#include <stdexcept>
#include <string>

namespace sm {

/// Input that cannot be used: unreadable or malformed file, or a mesh that is not closed,
/// manifold, connected and genus 0. The message names the file (when there is one) and the problem.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A computation that was asked for could not deliver a certified result (e.g. no valid spherical
/// map was found for a mesh). The message names the mesh and what failed.
class SolveError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Writing an output file failed.
class IOError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sm
