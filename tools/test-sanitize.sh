#!/usr/bin/env bash
# `make test-sanitize`: the core, the extension and the C++ tests built with AddressSanitizer and
# UndefinedBehaviorSanitizer (build/sanitize), then ctest and pytest against that build.
#
# Python itself is not instrumented, so the ASan runtime is preloaded; leak checking is on for the
# C++ tests and off for Python (the interpreter and torch keep memory until exit by design). The
# sanitized extension is imported from a staging copy of the package through a second virtual
# environment that sees the main one's packages but not its editable advplan (whose import hook
# would load the regular build). Left out under the sanitizers: building the wheel (the packaging
# and the new user's tests), notebooks (their kernels are other processes), Ray (its workers start
# their own Python), the browser test (chromedriver inherits the preloaded ASan runtime and exits
# at once) and the API reference (it reads the regular build's type stubs, which the staging copy
# does not have).
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/sanitize
venv=.venv
python="$venv/bin/python"
export PATH="$(realpath "$venv")/bin:$PATH"  # its cmake and ninja where the system has none
# The staging copy below sits under build/, so what finds ../shared/data from the package's own
# place (the suite's robots) is told where it is.
export ADVPLAN_SHARED_DATA="${ADVPLAN_SHARED_DATA:-$(realpath ..)/shared/data}"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DADVPLAN_SANITIZE=ON \
  -DADVPLAN_BUILD_TESTS=ON -DADVPLAN_BUILD_PYTHON=ON -DPython_EXECUTABLE="$PWD/$python" \
  -Dpybind11_DIR="$("$python" -m pybind11 --cmakedir)" >/dev/null
cmake --build "$build" --parallel "${ADVPLAN_SANITIZE_JOBS:-$(nproc)}"

export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 ctest --test-dir "$build" --output-on-failure

stage="$build/stage"
rm -rf "$stage" && mkdir -p "$stage"
cp -r python/advplan "$stage/advplan"
cp "$build"/_core*.so "$stage/advplan/"
ln -s "$PWD/data" "$stage/advplan/data"  # as an installed package has it
svenv="$build/venv"
if [[ ! -x "$svenv/bin/python" ]]; then
  "$python" -m venv --without-pip "$svenv"
fi
site=$("$python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
ssite=$("$svenv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "$site" > "$ssite/advplan-main-venv.pth"
# The editable install's .pth is in $site but only .pth files in the venv's own site folder run.
# libstdc++ is preloaded with it: else ASan's interceptor of __cxa_throw finds no real one to call
# (Python does not link libstdc++) and the first C++ exception aborts.
preload="$(gcc -print-file-name=libasan.so):$(gcc -print-file-name=libstdc++.so)"
LD_PRELOAD="$preload" ASAN_OPTIONS=detect_leaks=0:alloc_dealloc_mismatch=0 PYTHONPATH="$(realpath "$stage")" \
  ADVPLAN_EXPECT_SANITIZED=1 "$svenv/bin/python" -m pytest -q -p no:cacheprovider tests/python \
  -k "not packaging and not installs_the_wheel and not notebook and not ray and not chromium and not api_reference" "$@"
