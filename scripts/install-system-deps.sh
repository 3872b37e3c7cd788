#!/usr/bin/env bash
# Debian packages Robot Drummer needs: FluidSynth (audio), EGL/Mesa (MuJoCo
# offscreen rendering), OSMesa as a fallback renderer, Xvfb (the native viewer's
# window in headless tests). Installs only what is
# missing, so repeated `make` runs do not touch apt.
set -euo pipefail
pkgs=(libfluidsynth3 libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 xvfb)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if ! command -v apt-get >/dev/null; then
  echo "warning: apt-get not found; install these packages yourself: ${missing[*]}" >&2
  exit 0
fi
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "installing Debian packages: ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
