#!/usr/bin/env bash
# Installs the Pliant build tree into a prefix, then configures, builds and tests
# plugins/example on its own with find_package(pliant CONFIG REQUIRED), as a third party would.
set -euo pipefail
build_dir=$1 source_dir=$2 work=$3
rm -rf "$work"
cmake --install "$build_dir" --prefix "$work/prefix" >/dev/null
cmake -S "$source_dir/plugins/example" -B "$work/build" -G Ninja \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/build"
ctest --test-dir "$work/build" --output-on-failure
# The installed runner finds the installed plugins and the new one through PLIANT_PLUGIN_PATH.
PLIANT_PLUGIN_PATH="$work/build" "$work/prefix/bin/pliant" components HarmonicOscillator >/dev/null
echo "out-of-tree plugin built and tested against $work/prefix"
