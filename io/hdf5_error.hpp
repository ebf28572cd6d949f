// HDF5 keeps an error stack per thread; its innermost entry is the most specific (it carries errno and the file
// name for I/O failures), so that is what goes into our error messages. Shared by the HDF5 readers and writers.
#pragma once

#include <hdf5.h>

#include <string>

namespace numfrac {

// The innermost HDF5 error description ("" if none), clearing the stack.
inline std::string take_hdf5_error_detail() {
  std::string detail;
  const auto innermost = [](unsigned n, const H5E_error2_t* error, void* out) -> herr_t {
    if (n == 0 && error->desc != nullptr) *static_cast<std::string*>(out) = error->desc;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

}  // namespace numfrac
