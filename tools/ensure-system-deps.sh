#!/usr/bin/env bash
# Installs the Debian packages advplan builds against, when any is missing. Quick when all are there.
set -euo pipefail
packages=(
  build-essential pkg-config python3-venv
  libeigen3-dev libfcl-dev liburdfdom-dev libtinyxml-dev libassimp-dev libompl-dev
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev libboost-program-options-dev
  nlohmann-json3-dev libnanoflann-dev libgtest-dev
  "$@"  # extra packages a target needs (e.g. clang-14 for fuzzing)
)
missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if ((${#missing[@]})); then
  echo "installing Debian packages: ${missing[*]}"
  sudo=""
  [[ $(id -u) -ne 0 ]] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
