// Reads a scene file (TOML) into a validated Scene. Every error is an InputError naming the file, the key
// (and line when the file gives one) and what was expected; unknown keys are errors.
#pragma once

#include <string>
#include <vector>

#include "scene/scene.hpp"

namespace numfrac {

// overrides: "key.path=value" strings (the command line's --set), applied before validation. value is
// read as a TOML value (number, bool, array, quoted string); anything else is taken as a bare string.
Scene read_scene_file(const std::string& path, const std::vector<std::string>& overrides = {});

// The same from TOML text already in memory; `name` is used in messages in place of a file name.
Scene read_scene_text(const std::string& text, const std::string& name, const std::vector<std::string>& overrides = {});

// As read_scene_file and read_scene_text, for a distributed run: a [packing] file (without a bonds file or
// dataset, and without keep_largest_cluster) is checked row by row and summarised (PackingSpec::deferred)
// instead of held, so that each rank can read only its block of rows at set-up.
struct SceneReadOptions {
  bool defer_particle_files = false;
};
Scene read_scene_file(const std::string& path, const std::vector<std::string>& overrides,
                      const SceneReadOptions& options);
Scene read_scene_text(const std::string& text, const std::string& name, const std::vector<std::string>& overrides,
                      const SceneReadOptions& options);

}  // namespace numfrac
