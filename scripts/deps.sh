# shellcheck shell=bash
# Sourced by scripts/demo and scripts/test: install the Debian packages rtoc needs
# when they are missing (idempotent; nothing happens when all are present).
rtoc_install_deps() {
  local missing=()
  local pkg
  for pkg in "$@"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "rtoc: installing Debian packages: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -q >/dev/null || { echo "rtoc: apt-get update failed" >&2; return 1; }
  $sudo apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null ||
    { echo "rtoc: apt-get install failed: ${missing[*]}" >&2; return 1; }
}

# Packages every build needs.
RTOC_BUILD_PACKAGES=(cmake ninja-build g++ libeigen3-dev pkg-config ccache)
