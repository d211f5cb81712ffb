# Shared by scripts/setup.sh and scripts/setup-tests.sh: a step prints what it
# does, and a failed step names itself and exits non-zero.
sudo_cmd=""
[ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"

say() { echo "setup: $*" >&2; }

# step DESCRIPTION COMMAND...: runs COMMAND; on failure names the step.
step() {
  local what="$1"
  shift
  say "$what ..."
  if ! "$@"; then
    say "FAILED: $what (command: $*)"
    exit 1
  fi
}

# apt_install PACKAGE...: installs the packages (nothing when none is given).
apt_install() {
  [ $# -eq 0 ] && { say "  already installed"; return 0; }
  say "  apt-get install $*"
  $sudo_cmd apt-get update -qq && $sudo_cmd env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

# libclang itself (bindgen loads it), not libclang-cpp, which Debian ships
# without it.
has_libclang() {
  local f
  for f in /usr/lib/llvm-*/lib/libclang.so* /usr/lib/*-linux-gnu/libclang.so* \
    /usr/lib/*-linux-gnu/libclang-[0-9]*.so*; do
    [ -e "$f" ] && return 0
  done
  return 1
}
