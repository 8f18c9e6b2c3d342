#!/usr/bin/env bash
# fsw_math_same_bits_on_powerpc (ctest, label ppc): fsw_math_test's digest of every sin, cos, atan2
# and exp result from the host binary and from the PowerPC one under qemu-ppc must be equal
# (fsw/hal/fsw_math.h).   same_bits.sh HOST_BINARY PPC_BINARY QEMU
# Exit 77 (ctest SKIP_RETURN_CODE) when the PowerPC binary or qemu-ppc is missing.
set -euo pipefail
host=$1 ppc=$2 qemu=$3 n=400000
if [[ ! -x $ppc || ! -x $qemu ]]; then
  echo "SKIP: no PowerPC build ($ppc) or no qemu-ppc ($qemu): install gcc-powerpc-linux-gnu, libc6-dev-powerpc-cross, qemu-user"
  exit 77
fi
h=$("$host" --digest-only $n | grep '^digest')
p=$("$qemu" -cpu 750 "$ppc" --digest-only $n | grep '^digest')
echo "host (x86-64):       $h"
echo "PowerPC (qemu-ppc):  $p"
[[ -n $h && $h == "$p" ]] || { echo "FAIL: fsw_math gives other bits on PowerPC"; exit 1; }
