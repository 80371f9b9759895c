/* Test-only stand-in for Windows' bcryptprimitives.dll, which Wine 8.0 (Debian 12) lacks and Rust's std
 * imports for ProcessPrng. Built by tests/wine/run.sh into target/wine/; never shipped in an FMU. */
#include <windows.h>
#include <ntsecapi.h>

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length) {
    while (length > 0) {
        ULONG chunk = length > 0x10000000 ? 0x10000000 : (ULONG)length;
        if (!RtlGenRandom(data, chunk)) {
            return FALSE;
        }
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
