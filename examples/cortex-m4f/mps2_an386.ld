/* Linker script for QEMU's mps2-an386 (Arm MPS2+ with the AN386 FPGA image: Cortex-M4F).
 * Memory map of QEMU 7.2's hw/arm/mps2.c for AN385/AN386 (checked there and by experiment):
 *   0x00000000 .. 0x003fffff  ZBT SSRAM1, 4 MB: code and read-only data (the vector table at 0;
 *                             QEMU loads the ELF's segments here and boots from its vector table)
 *   0x20000000 .. 0x203fffff  ZBT SSRAM2&3, 4 MB: data, bss and the main stack (full descending
 *                             from the top). No heap: nothing in the firmware allocates.
 * On a real part put .data's load address in flash (AT> FLASH); here both are RAM, and the
 * reset handler still copies .data from its load image so the startup is the real one. */
ENTRY(Reset_Handler)

MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = DEFINED(STACK_SIZE) ? STACK_SIZE : 64K;

SECTIONS
{
  .text :
  {
    KEEP(*(.isr_vector))
    *(.text*)
    *(.rodata*)
    KEEP(*(.init))
    KEEP(*(.fini))
    . = ALIGN(4);
  } > CODE

  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > CODE

  . = ALIGN(4);
  __data_load = .;

  .data : AT(__data_load)
  {
    __data_start = .;
    *(.data*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM

  .bss (NOLOAD) :
  {
    __bss_start = .;
    *(.bss*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  /* The main stack at the top of RAM; __stack_limit is where a stack overflow would begin. */
  __stack_top = ORIGIN(RAM) + LENGTH(RAM);
  __stack_limit = __stack_top - STACK_SIZE;
  ASSERT(__bss_end <= __stack_limit, "data and bss overlap the stack")
}
