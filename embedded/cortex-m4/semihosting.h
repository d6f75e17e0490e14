/*
 * ARM semihosting (bkpt 0xAB) for the QEMU test programs: text output and exit.
 * QEMU needs -semihosting-config enable=on,target=native.
 */
#ifndef SEPAHRS_SEMIHOSTING_H
#define SEPAHRS_SEMIHOSTING_H

#define SEMIHOSTING_SYS_WRITE0 0x04
#define SEMIHOSTING_SYS_EXIT 0x18
#define SEMIHOSTING_APPLICATION_EXIT 0x20026 /* QEMU exits 0 */
#define SEMIHOSTING_RUNTIME_ERROR 0x20023    /* QEMU exits 1 */

static inline int semihosting_call(int operation, const void *argument)
{
    register int r0 __asm__("r0") = operation;
    register const void *r1 __asm__("r1") = argument;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

/* Writes a NUL-terminated string to the host's stdout. */
static inline void semihosting_write(const char *text)
{
    semihosting_call(SEMIHOSTING_SYS_WRITE0, text);
}

/* Ends QEMU: exit status 0 if ok, else 1. */
static inline void semihosting_exit(int ok)
{
    semihosting_call(SEMIHOSTING_SYS_EXIT,
                     (const void *)(ok ? SEMIHOSTING_APPLICATION_EXIT : SEMIHOSTING_RUNTIME_ERROR));
    for (;;) {
    }
}

#endif /* SEPAHRS_SEMIHOSTING_H */
