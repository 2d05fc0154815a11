#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Debian/Ubuntu packages to build and test fluxcal (umockdev and python3-gi
# emulate the USB and HID instruments; clang builds the fuzzers and the
# clang test build, clang-format checks the style; Eigen the
# speed reference in bench/), and the
# de_DE.UTF-8 locale the tests run the CLI under (it must not change any number).
set -eu
packages="build-essential g++ cmake ninja-build pkg-config binutils libgsl-dev libcmocka-dev
  abigail-tools libjansson-dev libdragonbox-dev libfast-float-dev libxml2-utils locales python3 python3-venv
  chromium-headless-shell libusb-1.0-0-dev libhidapi-dev zlib1g-dev umockdev libumockdev-dev
  gir1.2-umockdev-1.0 python3-gi clang clang-format libclang-rt-14-dev libeigen3-dev"
missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
sudo=""
[ "$(id -u)" -eq 0 ] || sudo=sudo
if [ -n "$missing" ]; then
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq $missing >/dev/null
fi
if ! locale -a 2>/dev/null | grep -qi '^de_DE\.utf-\?8$'; then
  $sudo sed -i 's/^# *de_DE.UTF-8 UTF-8/de_DE.UTF-8 UTF-8/' /etc/locale.gen
  grep -q '^de_DE.UTF-8 UTF-8' /etc/locale.gen || echo 'de_DE.UTF-8 UTF-8' | $sudo tee -a /etc/locale.gen >/dev/null
  $sudo locale-gen >/dev/null
fi
