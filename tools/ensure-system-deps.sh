#!/usr/bin/env bash
# Installs the Debian packages advplan builds against, when any is missing. Quick when all are there.
#
#   tools/ensure-system-deps.sh           the build's packages
#   tools/ensure-system-deps.sh fuzz      also Clang with its fuzzer and sanitizer runtimes
#   tools/ensure-system-deps.sh browser   also headless Chromium and its WebDriver
#
# Packages are installed exactly as on a fresh machine (--no-install-recommends), and after
# installing, the files a target needs are checked for by path, not by package name: clang-14 only
# *recommends* libclang-rt-14-dev, which holds libFuzzer and the ASan/UBSan runtimes, so a machine
# that got it some other way would hide its absence from a package-name check.
set -euo pipefail
packages=(
  build-essential pkg-config python3-venv
  libeigen3-dev libfcl-dev liburdfdom-dev libtinyxml-dev libassimp-dev libompl-dev
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev libboost-program-options-dev
  nlohmann-json3-dev libgtest-dev
)
# "glob|package that brings it": files that must exist once the packages are in.
required_files=()
for group in "$@"; do
  case "$group" in
    fuzz)
      packages+=(clang-14 libclang-rt-14-dev)
      required_files+=("/usr/bin/clang++-14|clang-14"
                       "/usr/lib/llvm-14/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a|libclang-rt-14-dev"
                       "/usr/lib/llvm-14/lib/clang/*/lib/linux/libclang_rt.asan-x86_64.a|libclang-rt-14-dev"
                       "/usr/lib/llvm-14/lib/clang/*/lib/linux/libclang_rt.ubsan_standalone-x86_64.a|libclang-rt-14-dev") ;;
    browser)
      packages+=(chromium chromium-driver)
      required_files+=("/usr/bin/chromium|chromium" "/usr/bin/chromedriver|chromium-driver") ;;
    *) echo "ensure-system-deps: unknown group '$group' (known: fuzz, browser)" >&2; exit 2 ;;
  esac
done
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
status=0
for entry in "${required_files[@]}"; do
  pattern=${entry%|*}
  # shellcheck disable=SC2086  # the pattern is a glob on purpose
  if ! compgen -G "$pattern" >/dev/null; then
    echo "ensure-system-deps: $pattern is missing (it comes with the Debian package ${entry#*|})" >&2
    status=1
  fi
done
exit $status
