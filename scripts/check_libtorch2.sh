#!/usr/bin/env bash
# Builds calibformer against LibTorch 2.x and runs the test suite, as `make test` does, inside a
# Debian trixie chroot (debootstrap) whose libtorch-dev is 2.6.0 (CPU). Where a CUDA toolkit
# with nccl.h is installed (CUDA_DIR), it also compiles the NCCL path of train/distributed.cpp
# against 2.6's headers (compile only: Debian ships no CUDA LibTorch to link against).
#
# Usage (as root; needs debootstrap and network access to deb.debian.org):
#   scripts/check_libtorch2.sh [CHROOT_DIR]      default CHROOT_DIR: /var/tmp/calibformer-trixie
#   env: SHARED_DIR (../shared), CUDA_DIR (/usr/local/cuda), JOBS (nproc)
# The chroot is kept for the next run (packages ~2 GB); the tree is copied into it afresh.
# docs/architecture.md "LibTorch 2.x" has what this found and what was changed for it.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
CHROOT=${1:-/var/tmp/calibformer-trixie}
SHARED=$(realpath "${SHARED_DIR:-$ROOT/../shared}")
CUDA_DIR=${CUDA_DIR:-/usr/local/cuda}
JOBS=${JOBS:-$(nproc)}
PACKAGES="cmake g++ make ninja-build ccache pkg-config libtorch-dev libopenblas0-openmp libgloo-dev
  libeigen3-dev libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libcli11-dev
  libyaml-cpp-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev"

[[ $(id -u) == 0 ]] || { echo "check_libtorch2: run as root (debootstrap, chroot, mount)" >&2; exit 1; }
command -v debootstrap >/dev/null || apt-get install -y -qq debootstrap >/dev/null

if [[ ! -x "$CHROOT/usr/bin/apt-get" ]]; then
  echo "check_libtorch2: debootstrap trixie into $CHROOT" >&2
  mkdir -p "$CHROOT"
  debootstrap --variant=minbase trixie "$CHROOT" http://deb.debian.org/debian >/dev/null
fi
cp /etc/resolv.conf "$CHROOT/etc/resolv.conf"

MOUNTS=()
cleanup() { for ((i = ${#MOUNTS[@]} - 1; i >= 0; i--)); do umount "${MOUNTS[i]}" || true; done; }
trap cleanup EXIT
bind() { mkdir -p "$2"; mount --bind "$1" "$2"; MOUNTS+=("$2"); }
bind /proc "$CHROOT/proc"
bind /dev "$CHROOT/dev"
bind "$SHARED" "$CHROOT/src/shared"

PACKAGES=$(echo $PACKAGES)  # one line, for the command string below
chroot "$CHROOT" env DEBIAN_FRONTEND=noninteractive bash -c \
  "apt-get update -qq && apt-get install -y -qq --no-install-recommends $PACKAGES >/dev/null"
echo "check_libtorch2: $(chroot "$CHROOT" dpkg-query -W -f='libtorch-dev ${Version}' libtorch-dev)" >&2

# The tracked and untracked-but-not-ignored files of this checkout (what CI would clone).
SRC="$CHROOT/src/calibformer"
mkdir -p "$SRC"
find "$SRC" -mindepth 1 -maxdepth 1 ! -name build -exec rm -rf {} +
(cd "$ROOT" && git ls-files -co --exclude-standard -z | tar --null -T - -cf -) | tar -C "$SRC" -xmf -  # -m: fresh mtimes, so the kept build dir rebuilds what changed

chroot "$CHROOT" bash -c "cd /src/calibformer &&
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCALIBFORMER_BUILD_BENCHMARKS=ON \
    -DCALIBFORMER_SHARED_DIR=/src/shared >/dev/null &&
  ninja -C build -j$JOBS &&
  cd build && ctest -j$JOBS -LE gpu --output-on-failure"

if [[ -f "$CUDA_DIR/include/nccl.h" && -f "$CUDA_DIR/include/cuda_runtime_api.h" ]]; then
  bind "$(realpath "$CUDA_DIR")" "$CHROOT/opt/cuda"
  # A CPU LibTorch lacks the header its CUDA build generates; its one definition is enough here.
  mkdir -p "$CHROOT/tmp/cuda_stub/c10/cuda/impl"
  printf '#pragma once\n#define C10_CUDA_BUILD_SHARED_LIBS\n' \
    > "$CHROOT/tmp/cuda_stub/c10/cuda/impl/cuda_cmake_macros.h"
  chroot "$CHROOT" bash -c "cd /src/calibformer && g++ -std=c++17 -fsyntax-only -Wall -Wextra \
    -DCALIBFORMER_USE_NCCL -Ilibcalibformer/include -isystem /usr/include/torch/csrc/api/include \
    -isystem /tmp/cuda_stub -isystem /opt/cuda/include libcalibformer/src/train/distributed.cpp"
  echo "check_libtorch2: the NCCL path of train/distributed.cpp compiles against LibTorch 2.6" >&2
else
  echo "check_libtorch2: no nccl.h under $CUDA_DIR: NCCL path not compiled" >&2
fi
echo "check_libtorch2: LibTorch 2.x build and tests passed" >&2
