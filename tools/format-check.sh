#!/usr/bin/env bash
# Checks C++ files against the repository's .clang-format without changing them (clang-format --dry-run
# -Werror): the files given as arguments, or every tracked C++ file. Prints each departure (file:line and the
# expected text), then one line naming the files that need `clang-format -i FILE`; exits 1 if there are any.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"

command -v clang-format >/dev/null || { echo "format-check: clang-format not found (bash tools/install-deps.sh)" >&2; exit 2; }
[ -f "$root/.clang-format" ] || { echo "format-check: $root/.clang-format is missing" >&2; exit 2; }

files=()
if [ $# -gt 0 ]; then
  files=("$@")
else
  while IFS= read -r f; do files+=("$root/$f"); done < <(git -C "$root" ls-files '*.cpp' '*.hpp' '*.h' '*.cc')
fi

failing=()
for f in "${files[@]}"; do
  [ -f "$f" ] || { echo "format-check: $f: no such file" >&2; exit 2; }
  # --style=file finds the .clang-format above the file; --fallback-style=none: never format by a default style.
  if ! clang-format --dry-run -Werror --style=file --fallback-style=none "$f"; then
    failing+=("${f#"$root"/}")
  fi
done

if [ ${#failing[@]} -gt 0 ]; then
  echo "format-check: ${#failing[@]} of ${#files[@]} files differ from .clang-format: ${failing[*]}" >&2
  exit 1
fi
echo "format-check: ${#files[@]} files match .clang-format"
