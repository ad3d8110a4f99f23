#!/usr/bin/env bash
# The test command of the README: installs what is missing, builds, runs the default test set.
# Long validation runs carry the CTest label "slow" and are left out; run them with
#   tools/test.sh -L slow
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/tools/build.sh" default
cd "$here"
if [ $# -eq 0 ]; then
  set -- -LE slow
fi
ctest --preset default --output-on-failure "$@"
