#!/usr/bin/env bash
# Installs what pipeslam needs on Debian 12 (skipping what is there) and builds it in Release.
# Idempotent: a second run installs nothing and rebuilds only what changed.
#   ./setup.sh            set up and build
#   ./setup.sh test       set up, build, run every test (CTest)
#   ./setup.sh run        set up, build, run the main job (simulate the default world)
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(build-essential cmake pkg-config git
          libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libembree-dev libgtest-dev
          libceres-dev libpcl-dev liboctomap-dev libvtk9-dev libosmesa6-dev libassimp-dev)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node.js and npm are part of the toolchain for the browser UI that is still to come (issue 6);
# Debian's packages are used only when no node is on the PATH already.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

PRESET=${PIPESLAM_PRESET:-release}
cmake --preset "$PRESET" >/dev/null
cmake --build --preset "$PRESET" -j"$(nproc)"

case "${1:-build}" in
  build) ;;
  test) ctest --preset "$PRESET" -j"$(nproc)" ;;
  run)
    shift
    ./build/"$PRESET"/app/pipeslam worlds
    ./build/"$PRESET"/app/pipeslam simulate --world "${PIPESLAM_WORLD:-kunming}" \
      --out "runs/${PIPESLAM_RUN:-demo}" --force "$@"
    ;;
  *) echo "usage: ./setup.sh [build|test|run]" >&2; exit 2 ;;
esac
