// Error types shared by every layer.
#pragma once

#include <stdexcept>

namespace numfrac {

// Any error in a scene, a restart file or the command line: one message naming the file, key/line and what
// was expected. main() prints it and exits with status 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The run became unstable or non-finite; the message names the step, the particle and what to change.
struct UnstableError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace numfrac
