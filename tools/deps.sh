#!/usr/bin/env bash
# Installs the Debian packages quicksand builds and tests with, if any is missing; with arguments,
# those packages instead (tools/bench-deps.sh uses this).
# Everything comes from Debian's archive; nothing is downloaded at build time.
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config
      libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler
      libeigen3-dev libsundials-dev libfmt-dev nlohmann-json3-dev
      libgtest-dev googletest python3 python3-matplotlib python3-zmq python3-protobuf)
[ $# -gt 0 ] && pkgs=("$@")
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "quicksand: installing missing Debian packages: ${missing[*]}" >&2
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
fi
