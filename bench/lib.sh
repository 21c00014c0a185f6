# Shared by the bench drivers (sourced, not run): progress steps, short hashes for cache stamps,
# the machine line every results file carries, and a private DDS domain per run (issue #14).
# shellcheck shell=bash

# "==> [HH:MM:SS] what": one line per step of a long run.
step() { printf '\n==> [%s] %s\n' "$(date +%H:%M:%S)" "$*"; }

# First 16 hex digits of a file's SHA-256 (cache stamps, results headers).
sha16() { sha256sum "$1" | cut -c1-16; }

# "2-core Debian GNU/Linux 12 (bookworm), <CPU model>, 23 GiB, no GPU".
machine_line() {
  local os cpu gib
  os=$(. /etc/os-release && echo "$PRETTY_NAME")
  cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)
  gib=$(free -g | awk '/Mem:/ {print $2}')
  echo "$(nproc)-core $os, ${cpu:-unknown CPU}, $gib GiB, no GPU"
}

# A DDS domain in [first, first + count): benchmark servers stay off the test suites' 100..149.
random_domain() { echo $(($1 + RANDOM % $2)); }
