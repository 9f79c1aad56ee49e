#!/usr/bin/env bash
# The C++ lines changed since the commit in tests/format/BASE must be as clang-format 14
# formats them (.clang-format: Google style, 100 columns). Lines older than that commit are
# left as they are: the check holds the habit for new code, it does not reformat history. A new
# file is seen once it is tracked (git add).
#   tests/format/check_changed_lines.sh          report the lines to change (exit 1 if any)
#   tests/format/check_changed_lines.sh --fix    reformat those lines in place
set -euo pipefail
cd "$(dirname "$0")/../.."
base=$(tr -d '[:space:]' < tests/format/BASE)
diff_tool=$(command -v clang-format-diff-14 || true)
if [ -z "$diff_tool" ]; then
  echo "format check: clang-format-diff-14 not found (Debian package clang-format-14)" >&2
  exit 1
fi
if ! git cat-file -e "$base^{commit}" 2>/dev/null &&
   [ "$(git rev-parse --is-shallow-repository 2>/dev/null)" = "true" ]; then
  git fetch --quiet --unshallow 2>/dev/null || true  # a shallow clone: try for the history
fi
if ! git cat-file -e "$base^{commit}" 2>/dev/null; then
  echo "format check: the base commit $base (tests/format/BASE) is not in this clone's history" >&2
  exit 1
fi
# The working tree against the base: committed and uncommitted changes alike. A file moved or
# split off since the base keeps its old lines' history: renames and copies are followed even
# when the file has since changed by more than git's default half (-M30% -C30%).
changes=$(git diff -M30% -C30% -U0 --no-color "$base" -- '*.cpp' '*.h')
if [ "${1:-}" = "--fix" ]; then
  [ -n "$changes" ] && printf '%s\n' "$changes" | "$diff_tool" -p1 -i -binary clang-format-14
  exit 0
fi
# clang-format-diff exits 0 with the differences on stdout; non-zero only when it failed.
report=$(printf '%s\n' "$changes" | "$diff_tool" -p1 -binary clang-format-14)
if [ -n "$report" ]; then
  printf '%s\n' "$report"
  echo "format check: the lines above, changed since $base, are not clang-format-14's;" \
       "tests/format/check_changed_lines.sh --fix reformats them" >&2
  exit 1
fi
echo "format check: every C++ line changed since ${base:0:12} is formatted"
