// libFuzzer target: TOML text -> Scene (io/scene_reader). Every input must end in a Scene or one InputError;
// any other exception, a crash, a leak or undefined behaviour is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "io/scene_reader.hpp"
#include "model/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    numfrac::read_scene_text(text, "fuzz.toml");
  } catch (const numfrac::InputError&) {
  }
  return 0;
}
