#!/usr/bin/env bash
# Runs a Windows executable under Wine, for cargo as the runner of the x86_64-pc-windows-gnu target
# (CARGO_TARGET_X86_64_PC_WINDOWS_GNU_RUNNER), with a prefix of the project's own and the test-only
# bcryptprimitives.dll stand-in on Wine's PATH.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
wine_dir="$root/target/wine"
mkdir -p "$wine_dir"
standin="$wine_dir/bcryptprimitives.dll"
if [ ! -f "$standin" ] || [ "$root/tests/wine/bcryptprimitives.c" -nt "$standin" ]; then
    x86_64-w64-mingw32-gcc -O2 -shared -o "$standin" "$root/tests/wine/bcryptprimitives.c" -ladvapi32
fi
export WINEPREFIX="$wine_dir/prefix"
export WINEDEBUG="${WINEDEBUG:--all}"
export WINEPATH="$(winepath -w "$wine_dir" 2>/dev/null)"
exec wine "$@"
