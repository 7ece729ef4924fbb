#!/usr/bin/env bash
# clang-format over every C++ file of the repository (.clang-format at the top).
#   scripts/format.sh           # reformat in place
#   scripts/format.sh --check   # list the files that differ; exit 1 if any (scripts/test.sh, CI)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
command -v clang-format > /dev/null || { echo "format: clang-format is missing; run scripts/setup.sh" >&2; exit 2; }
# Tracked files and new ones not yet added (not the ignored build trees): a file is checked
# before its first commit, not only after it.
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.cpp' '*.hpp' '*.h' '*.cc')
if [ "${1:-}" = --check ]; then
  bad=()
  for f in "${files[@]}"; do
    clang-format --dry-run -Werror "$f" > /dev/null 2>&1 || bad+=("$f")
  done
  if [ "${#bad[@]}" -gt 0 ]; then
    echo "format: ${#bad[@]} of ${#files[@]} C++ files differ from .clang-format (fix: scripts/format.sh):" >&2
    printf '  %s\n' "${bad[@]}" >&2
    exit 1
  fi
  echo "format: ${#files[@]} C++ files match .clang-format"
elif [ $# -eq 0 ]; then
  clang-format -i "${files[@]}"
else
  echo "usage: scripts/format.sh [--check]" >&2
  exit 2
fi
