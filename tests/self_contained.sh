#!/usr/bin/env bash
# Fails when the build, a test, a benchmark, a script or a scene names a path outside the
# repository: a plain clone has nothing beside it, so such a path works only on machines that
# happen to have it. Usage: self_contained.sh SOURCE_DIR
set -euo pipefail
cd "$1"
# The files to check: those git lists, or (in a copy without .git, as CI's isolated run is)
# the same folders found on disk, build folders left out.
list_files() {
  if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    git ls-files --cached --others --exclude-standard -- CMakeLists.txt CMakePresets.json '*.cmake' \
      '*/CMakeLists.txt' scripts scenes tests app '*/src/*' '*/include/*' '*/test/*' '*/bench/*'
  else
    find . -path ./build -prune -o -type f \( -name CMakeLists.txt -o -name CMakePresets.json \
      -o -name '*.cmake' -o -path './scripts/*' -o -path './scenes/*' -o -path './tests/*' \
      -o -path './app/*' -o -path '*/src/*' -o -path '*/include/*' -o -path '*/test/*' \
      -o -path '*/bench/*' \) -print | sed 's|^\./||'
  fi
}
# The pattern is assembled from pieces so that this file does not match itself.
folder=shared root=work
pattern="\\.\\./${folder}|/${root}/|PLIANT_${folder^^}|\"${folder}/"
hits=$(list_files 2>/dev/null | xargs -r grep -nIE "$pattern" 2>/dev/null || true)
if [ -n "$hits" ]; then
  echo "self_contained: these lines name a path outside the repository; copy what they need"
  echo "into the project (e.g. calibration/data/, tests/reference/) and point them there:"
  echo "$hits"
  exit 1
fi
echo "self_contained: no path outside the repository in the build, tests, scripts or scenes"
