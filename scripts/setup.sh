#!/usr/bin/env bash
# Installs the Debian packages calibformer needs. Idempotent: quiet and fast when all are present.
set -euo pipefail
PACKAGES=(
  cmake g++ make ninja-build ccache pkg-config clang-14 libclang-rt-14-dev clang-format
  libtorch-dev libopenblas0-openmp libgloo-dev
  libeigen3-dev libceres-dev libnanoflann-dev zlib1g-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  libopencv-calib3d-dev libopencv-contrib-dev
  libcli11-dev libyaml-cpp-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
)
# Free disk under the tree: `make test` fills about 4 GB (its build folders, 2.2 GB of them the
# LibTorch build, and what ccache keeps), the packages about 3 GB more where they are missing.
NEED_GB=${CALIBFORMER_NEED_GB:-5}
free_gb=$(df -Pk . | awk 'NR == 2 { printf "%d", $4 / 1048576 }')
if [ "${free_gb:-0}" -lt "$NEED_GB" ]; then
  echo "setup: warning: $free_gb GB free under $(pwd), expected at least $NEED_GB GB for the" \
       "build folders and ccache; a full disk stops the build with 'No space left on device'" >&2
fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then exit 0; fi
echo "setup: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq >/dev/null
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done" >&2
