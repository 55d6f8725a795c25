#!/usr/bin/env bash
# Installs the Debian 12 packages intercept needs, only those missing
# (apt-get update once, and only when something is missing). Idempotent.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev
  nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libpcl-dev
  clang-14 libclang-rt-14-dev llvm-14 python3  # scripts/sanitize.sh, scripts/fuzz.sh
  jupyter-nbconvert python3-ipykernel python3-matplotlib python3-numpy python3-pandas  # notebooks
  pybind11-dev python3-dev python3-pytest python3-distributed  # python/ and tests/python
  # the optional ROS 1 module ros/ (INTERCEPT_WITH_ROS): bags, intercept_node, roscore for its test
  librosbag-dev libroscpp-dev libsensor-msgs-dev libnav-msgs-dev libgeometry-msgs-dev
  libtf2-msgs-dev ros-core python3-rosbag
)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "deps: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
