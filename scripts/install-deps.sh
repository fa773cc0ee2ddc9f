#!/usr/bin/env bash
# Installs every build, test and run dependency of doggy from Debian 12 packages.
# Idempotent: apt-get skips what is already installed. Needs root (or sudo).
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # the six required numerical / vision libraries
  coinor-libipopt-dev      # Ipopt: hard-constrained trajectory optimisation
  libnlopt-cxx-dev         # NLopt: derivative-free and SQP alternatives
  libeigen3-dev            # Eigen: fixed-size linear algebra everywhere
  libceres-dev             # Ceres: calibration (sparse nonlinear least squares)
  libopencv-dev            # OpenCV: the stereo camera (robot/perception)
  libsundials-dev          # SUNDIALS CVODE: the continuous-time plant
  # application libraries
  libcli11-dev             # command line
  libyaml-cpp-dev          # parameter and config files
  libspdlog-dev libfmt-dev # logging
  nlohmann-json3-dev       # summary.json
  libsqlite3-dev           # the sweep results database
  # sound localisation (robot/sound, docs/sound.md)
  libfftw3-dev             # FFTW3: the GCC-PHAT correlation, the filter's spectra, convolution
  libsndfile1-dev          # libsndfile: two-channel WAV recordings in and out
  libasound2-dev           # ALSA: live capture from a sound card (the listen command's --device)
  espeak-ng                # speech for the synthetic scenes (espeak-ng --stdout writes WAV)
  sox                      # converting and inspecting recordings by hand
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # plots (PNG via the pngcairo terminal)
  gnuplot-nox
  # Debian's Python for the repository's checks (scripts/check-docs.py, scripts/compare-outputs.py)
  python3
  # sweeps: GNU parallel runs shards side by side (scripts/sweep-shard-check.sh, docs/sweeps.md)
  parallel
  # the Cortex-M4 firmware (preset m4) and processor in the loop: the cross compiler, its C and
  # C++ libraries (newlib), and QEMU's MPS2 AN386 board to run the images on
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib
  qemu-system-arm
)

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
