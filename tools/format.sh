#!/usr/bin/env bash
# Formats the tracked C++/CUDA sources (git ls-files: *.cpp *.hpp *.cu *.cuh *.h) with
# clang-format and the checked-in .clang-format.
#   tools/format.sh            rewrite the files in place
#   tools/format.sh --check    change nothing; list the files that would change and exit 1
# CLANG_FORMAT names the binary (default clang-format; CI: Debian 12's clang-format 14).
set -euo pipefail
cd "$(dirname "$0")/.."

check=0
case "${1:-}" in
  "") ;;
  --check) check=1 ;;
  -h | --help) sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  *) echo "format.sh: unknown argument '$1' (use --check or nothing)" >&2; exit 2 ;;
esac

clang_format=${CLANG_FORMAT:-clang-format}
command -v "$clang_format" >/dev/null || {
  echo "format.sh: $clang_format not found (Debian: apt-get install clang-format)" >&2
  exit 2
}
[ -f .clang-format ] || { echo "format.sh: no .clang-format at the top level" >&2; exit 2; }

git rev-parse --is-inside-work-tree >/dev/null 2>&1 || {
  echo "format.sh: not a git checkout (the file list comes from git ls-files)" >&2
  exit 2
}
files=()
while IFS= read -r -d '' f; do
  [ -f "$f" ] && files+=("$f")  # tracked but deleted in the work tree: nothing to format
done < <(git ls-files -z -- '*.cpp' '*.hpp' '*.cu' '*.cuh' '*.h')
if [ ${#files[@]} -eq 0 ]; then
  echo "format.sh: no tracked C++/CUDA files"
  exit 0
fi

if [ "$check" = 0 ]; then
  "$clang_format" -i --style=file "${files[@]}"
  echo "format.sh: formatted ${#files[@]} files"
  exit 0
fi

failed=()
for f in "${files[@]}"; do
  "$clang_format" --dry-run --Werror --style=file "$f" >/dev/null 2>&1 || failed+=("$f")
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "format.sh: ${#failed[@]} of ${#files[@]} files are not formatted as .clang-format says" \
       "($("$clang_format" --version)):"
  printf '  %s\n' "${failed[@]}"
  echo "run: bash tools/format.sh   (or $clang_format -i FILE) and review the diff"
  exit 1
fi
echo "format.sh: all ${#files[@]} files formatted"
