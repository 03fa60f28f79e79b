/* Startup for the STM32F405 harness (deploy/mcu): the vector table and a reset handler that
 * enables the FPU before any float instruction, copies .data, zeroes .bss and calls main().
 * Written for this harness from the ARMv7-M architecture: the vector table layout (initial SP,
 * then the exception handlers) and CPACR (0xE000ED88, CP10 and CP11 full access in bits 20-23).
 * Any fault ends the program through semihosting with exit status 3, so that a fault under
 * emulation fails the test at once instead of hanging it.
 */
#include <stdint.h>
#include <stdlib.h>

extern uint32_t _estack, _sidata, _sdata, _edata, _sbss, _ebss;
int main(void);

void Reset_Handler(void);
void Fault_Handler(void);

#define CPACR (*(volatile uint32_t*)0xE000ED88u)

void Reset_Handler(void) {
  /* Without CP10/CP11 access the first FP instruction is a UsageFault (NOCP). */
  CPACR |= 0xFu << 20;
  __asm volatile("dsb\n\tisb" ::: "memory");
  {
    const uint32_t* src = &_sidata;
    uint32_t* dst;
    for (dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  }
  exit(main());
}

void Fault_Handler(void) { _Exit(3); }

/* newlib's exit() calls _fini and __libc_init_array would call _init; with -nostartfiles there
 * is no crti/crtn to provide them. */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

/* Core exceptions of ARMv7-M: 1 reset, 2 NMI, 3 HardFault, 4 MemManage, 5 BusFault,
 * 6 UsageFault, 7-10 reserved, 11 SVCall, 12 DebugMonitor, 13 reserved, 14 PendSV, 15 SysTick.
 * The harness enables no interrupt (SysTick runs without its exception), so the table stops here. */
__attribute__((section(".isr_vector"), used)) static void (*const vector_table[16])(void) = {
    (void (*)(void))(&_estack),
    Reset_Handler,
    Fault_Handler, /* NMI */
    Fault_Handler, /* HardFault */
    Fault_Handler, /* MemManage */
    Fault_Handler, /* BusFault */
    Fault_Handler, /* UsageFault */
    0, 0, 0, 0,
    Fault_Handler, /* SVCall */
    Fault_Handler, /* DebugMonitor */
    0,
    Fault_Handler, /* PendSV */
    Fault_Handler, /* SysTick */
};
