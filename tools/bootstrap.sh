#!/usr/bin/env bash
# Installs what qcar needs to build, test and plot on Debian 12, as root
# (scipy: the experiments' independent oracles and .mat reading).
# Non-interactive and idempotent: packages already present are not touched,
# and apt-get runs only when something is missing.
#   bash tools/bootstrap.sh          what the build, the tests and CI need
#   bash tools/bootstrap.sh --fuzz   also clang and libFuzzer, for tools/fuzz.sh
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev libnlopt-cxx-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev libboost-dev libqd-dev libssl-dev libmatio-dev
  python3 python3-numpy python3-matplotlib python3-scipy
  pybind11-dev python3-dev python3-pytest python3-distributed
)
if [[ "${1:-}" == "--fuzz" ]]; then
  packages+=(clang libclang-rt-dev)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "bootstrap: all ${#packages[@]} packages present"
  exit 0
fi

if [[ $(id -u) -ne 0 ]]; then
  SUDO=sudo
else
  SUDO=
fi
echo "bootstrap: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" </dev/null
