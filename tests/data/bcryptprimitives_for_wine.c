/*
 * Test support, Windows only: a bcryptprimitives.dll for Wine 8.0 (Debian 12), which has
 * none.  fmpy's container library (written in Rust) imports ProcessPrng from it, as every
 * Rust program since Rust 1.78 does; Windows 10 and later have it.  Placed beside the
 * test host program (the first folder Windows searches), it lets the container DLL load
 * under Wine; on Windows itself the system's DLL is used and this file plays no part.
 * ProcessPrng is forwarded to bcrypt.dll's system generator, which Wine has.
 */
#include <windows.h>
#include <bcrypt.h>

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T size)
{
    return BCryptGenRandom(NULL, data, (ULONG)size, BCRYPT_USE_SYSTEM_PREFERRED_RNG) == 0;
}
