/*
 * Minimal Cortex-M4F startup for the QEMU MPS2 AN386 board: vector table, reset
 * handler (FPU on, .data copied, .bss zeroed, main, exit by semihosting) and a
 * fault handler that reports and exits non-zero.
 */
#include <stdint.h>
#include <string.h>

#include "semihosting.h"

extern uint32_t __data_start, __data_end, __data_load, __bss_start, __bss_end, __stack_top;
int main(void);

#define CPACR (*(volatile uint32_t *)0xE000ED88u)
#define CPACR_CP10_CP11_FULL (0xFu << 20) /* full access to the FPU coprocessors */

void reset_handler(void)
{
    CPACR |= CPACR_CP10_CP11_FULL;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    memcpy(&__data_start, &__data_load, (size_t)((char *)&__data_end - (char *)&__data_start));
    memset(&__bss_start, 0, (size_t)((char *)&__bss_end - (char *)&__bss_start));
    semihosting_exit(main() == 0);
}

void fault_handler(void)
{
    semihosting_write("FAULT: processor exception\n");
    semihosting_exit(0);
}

typedef void (*vector)(void);

/* Initial stack pointer, then the exception handlers (reset, NMI, HardFault, MemManage, BusFault, UsageFault). */
__attribute__((section(".vectors"), used)) static const vector VECTORS[] = {
    (vector)(uintptr_t)&__stack_top, reset_handler, fault_handler, fault_handler, fault_handler, fault_handler,
    fault_handler,
};
