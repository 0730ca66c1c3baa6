/* A stand-in for Windows 10's bcryptprimitives.dll for the Wine test only:
 * Wine 8 (Debian 12) lacks its ProcessPrng, which Rust's std imports for
 * its random keys. This test DLL sits beside the test harness, never in
 * an FMU: real Windows 10 and later have the system one. ProcessPrng is
 * answered by RtlGenRandom (advapi32's SystemFunction036), the generator
 * older Windows and Wine have. */
#include <windows.h>

BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length);

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T len) {
    while (len > 0) {
        ULONG n = len > 0x10000000 ? 0x10000000 : (ULONG)len;
        if (!SystemFunction036(data, n)) return FALSE;
        data += n;
        len -= n;
    }
    return TRUE;
}
