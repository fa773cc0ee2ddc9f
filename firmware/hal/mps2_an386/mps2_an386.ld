/* Memory map of the MPS2 board with the AN386 FPGA image (ARM Application Note AN386; QEMU's
 * hw/arm/mps2.c models the same map as for AN385):
 *
 *   0x00000000  4 MiB  ZBT SSRAM1      code, read-only data, the initial values of .data
 *                                      (the board's boot memory: the vector table sits at 0)
 *   0x20000000  4 MiB  ZBT SSRAM2 & 3  stack, .data, .bss
 *   0x21000000 16 MiB  PSRAM           unused
 *   0x40000000         APB peripherals: TIMER0 0x40000000, TIMER1 0x40001000, UART0 0x40004000
 *
 * SSRAM1 is RAM (the board's MCC loads the image into it from the SD card; QEMU's -kernel loads
 * the ELF's sections there), so "flash" below means the code memory, not a flash device.
 */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  DATA (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)

/* The main stack. It sits at the bottom of DATA, growing down towards 0x20000000, so an
 * overflow leaves RAM (QEMU: an unassigned region) instead of overwriting .data and .bss.
 * 8 KiB: about four times the deepest call chain of the images (2 KiB: the Kalman filter's
 * prediction inside Firmware::step); check-firmware-elf.sh computes that chain from the
 * compiler's call graph and fails the build's checks if it outgrows this. */
DOGGY_STACK_SIZE = 8K;

SECTIONS
{
  .vectors ORIGIN(CODE) :
  {
    KEEP(*(.vectors))
  } > CODE

  .text :
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > CODE

  /* Unwinding tables: nothing of the firmware unwinds (-fno-exceptions), but libgcc's helpers
   * carry entries; they are kept where the toolchain expects them. */
  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > CODE

  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > CODE

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    . += DOGGY_STACK_SIZE;
    . = ALIGN(8);
    __stack_top = .;
  } > DATA

  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > DATA AT > CODE
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > DATA

  /* Left as it is at reset (board.cpp's boot counter). */
  .noinit (NOLOAD) :
  {
    *(.noinit .noinit.*)
  } > DATA

  /* No heap: nothing may allocate (check-firmware-elf.sh). */

  /DISCARD/ :
  {
    *(.fini_array .fini_array.*)
  }
}
