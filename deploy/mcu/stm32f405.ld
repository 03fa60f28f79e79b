/* Linker script for the STM32F405 (the Crazyflie 2.x MCU) running the exported policy's harness.
 *
 * Flash: 1 MiB at 0x08000000. RAM: the 128 KiB of SRAM1 + SRAM2 at 0x20000000 (contiguous).
 * QEMU's netduinoplus2 maps 192 KiB there, so only this script keeps a build inside the real
 * part: everything (data, bss, the reserved heap and stack) must fit in 128 KiB or the link fails.
 * The 64 KiB of CCM at 0x10000000 is not used: QEMU 7.2 does not model it (docs/onboard.md).
 */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

/* Reserved at the top of RAM; the link fails if the sections below leave less. The heap is for
 * newlib's stdio buffers (semihosting printf); the policy itself allocates nothing. */
_min_heap_size = 8K;
_min_stack_size = 8K;
_estack = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
  .isr_vector : {
    . = ALIGN(4);
    KEEP(*(.isr_vector))
    . = ALIGN(4);
  } >FLASH

  .text : {
    . = ALIGN(4);
    *(.text .text.*)
    *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
    KEEP(*(.init))
    KEEP(*(.fini))
    . = ALIGN(4);
  } >FLASH

  .rodata : {
    . = ALIGN(4);
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } >FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } >FLASH
  .ARM.exidx : {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } >FLASH

  .init_array : {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } >FLASH
  .fini_array : {
    __fini_array_start = .;
    KEEP(*(SORT(.fini_array.*)))
    KEEP(*(.fini_array))
    __fini_array_end = .;
  } >FLASH
  .preinit_array : {
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
  } >FLASH

  /* Initialised data: stored in flash, copied to RAM by the reset handler. */
  _sidata = LOADADDR(.data);
  .data : {
    . = ALIGN(4);
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(4);
    _edata = .;
  } >RAM AT>FLASH

  .bss (NOLOAD) : {
    . = ALIGN(4);
    _sbss = .;
    __bss_start__ = _sbss;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
    __bss_end__ = _ebss;
  } >RAM

  /* newlib's sbrk grows the heap from `end` towards the stack. */
  .heap_and_stack (NOLOAD) : {
    . = ALIGN(8);
    PROVIDE(end = .);
    PROVIDE(_end = .);
    . = . + _min_heap_size;
    . = . + _min_stack_size;
    . = ALIGN(8);
  } >RAM

  .ARM.attributes 0 : { *(.ARM.attributes) }
}

ASSERT(_estack - ADDR(.heap_and_stack) >= _min_heap_size + _min_stack_size,
       "the harness does not fit in the STM32F405's 128 KiB of SRAM")
