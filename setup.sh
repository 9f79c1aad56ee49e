#!/usr/bin/env bash
# Installs what pipeslam needs on Debian 12 (skipping what is there) and builds it in Release.
# Idempotent: a second run installs nothing and rebuilds only what changed.
#   ./setup.sh            set up and build
#   ./setup.sh test       set up, build, run every test (CTest), the format check of the C++
#                         lines changed since tests/format/BASE, then the two libFuzzer targets
#                         (parsers; CAD through the isolated importer) for a bounded time each
#                         (PIPESLAM_FUZZ_SECONDS, default 60)
#   ./setup.sh run        set up, build, run the main job (simulate and estimate the default world,
#                         then serve the UI on it)
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(build-essential cmake pkg-config git
          libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libembree-dev libgtest-dev
          libceres-dev libsuitesparse-dev libpcl-dev liboctomap-dev libvtk9-dev libosmesa6-dev libassimp-dev
          libcpp-httplib-dev libsqlite3-dev zlib1g-dev libzstd-dev chromium poppler-utils wrk
          clang libclang-rt-14-dev clang-format-14 python3)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node.js and npm: three.js for the UI and playwright-core for the browser tests (which drive
# Debian's chromium, never a downloaded browser). Debian's packages only when no node is on the
# PATH already.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The UI's npm packages, exactly as locked (again only when the lock file changed).
if [ ! -f web/ui/node_modules/.package-lock.json ] || \
   [ web/ui/package-lock.json -nt web/ui/node_modules/.package-lock.json ]; then
  (cd web/ui && npm ci --no-audit --no-fund --loglevel=error)
fi

PRESET=${PIPESLAM_PRESET:-release}
cmake --preset "$PRESET" >/dev/null
cmake --build --preset "$PRESET" -j"$(nproc)"

case "${1:-build}" in
  build) ;;
  test)
    ctest --preset "$PRESET" -j"$(nproc)"
    tests/format/check_changed_lines.sh
    PIPESLAM_CAD_WORKER=build/"$PRESET"/app/pipeslam-cad-worker tests/fuzz/run_fuzzers.sh "${PIPESLAM_FUZZ_SECONDS:-60}"
    ;;
  run)
    shift
    RUN=${PIPESLAM_RUN:-demo}
    ./build/"$PRESET"/app/pipeslam worlds
    # The default world's run, once: a finished run folder is kept, not recomputed.
    if [ ! -f "runs/$RUN/manifest.json" ]; then
      ./build/"$PRESET"/app/pipeslam run --world "${PIPESLAM_WORLD:-kunming}" --out "runs/$RUN" --force "$@" ||
        echo "setup: a mission did not complete (see runs/$RUN/report.json); serving what was written"
    fi
    echo "review the run: http://127.0.0.1:${PIPESLAM_PORT:-8080}/?run=$RUN"
    exec ./build/"$PRESET"/app/pipeslam serve --runs runs --port "${PIPESLAM_PORT:-8080}"
    ;;
  *) echo "usage: ./setup.sh [build|test|run]" >&2; exit 2 ;;
esac
