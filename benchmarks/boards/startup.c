/* startup.c: the least a Cortex-M needs to run the closed-loop driver under QEMU: a vector
 * table (initial stack pointer, reset and fault handlers), the FPU switched on before any
 * floating-point instruction, .data copied and .bss cleared, newlib's semihosting streams
 * opened, then main() and exit() (semihosting SYS_EXIT ends QEMU). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

extern uint32_t __stack_top, __data_load, __data_start, __data_end, __bss_start__, __bss_end__;
extern void initialise_monitor_handles(void);
extern int main(int argc, char **argv);

void reset_handler(void);
void fault_handler(void);

__attribute__((section(".vectors"), used)) void (*const vectors[16])(void) = {
    (void (*)(void))(&__stack_top), /* initial stack pointer */
    reset_handler,                  /* reset */
    fault_handler,                  /* NMI */
    fault_handler,                  /* HardFault */
    fault_handler,                  /* MemManage */
    fault_handler,                  /* BusFault */
    fault_handler,                  /* UsageFault: e.g. an FPU instruction with the FPU off */
};

void reset_handler(void) {
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    uint32_t *src = &__data_load, *dst = &__data_start;
    *cpacr |= 0xFu << 20; /* CP10, CP11: full access to the FPU */
    __asm volatile("dsb\n\tisb" ::: "memory");
    while (dst < &__data_end) *dst++ = *src++;
    for (dst = &__bss_start__; dst < &__bss_end__;) *dst++ = 0u;
    initialise_monitor_handles();
    exit(main(0, 0));
}

void fault_handler(void) {
    puts("FAULT");
    exit(99);
}
