#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Debian/Ubuntu packages to build and test fluxcal.
set -eu
packages="build-essential g++ cmake ninja-build pkg-config binutils libgsl-dev libcmocka-dev abigail-tools"
missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
sudo=""
[ "$(id -u)" -eq 0 ] || sudo=sudo
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq $missing >/dev/null
