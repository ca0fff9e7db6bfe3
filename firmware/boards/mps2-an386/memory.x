/* The AN386 memory map as QEMU's mps2-an386 models it (hw/arm/mps2.c, checked with `info mtree`). */
MEMORY
{
  /* ZBT SSRAM1, 4 MiB at 0: the code memory. The vector table sits here (VTOR resets to 0) and
     QEMU's -kernel loads the ELF here. It is RAM on the board, "FLASH" only to cortex-m-rt. */
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  /* ZBT SSRAM2&3, 4 MiB at 0x20000000. The stack takes its first 64 KiB so that it cannot grow
     into the statics (an overflow runs off the bottom of SSRAM2 instead) and so that painting and
     counting it (stack_free) stays cheap; the statics take the rest. */
  STACK : ORIGIN = 0x20000000, LENGTH = 64K
  RAM   : ORIGIN = 0x20010000, LENGTH = 4M - 64K
}

/* cortex-m-rt: the initial SP, and the low end that the paint-stack feature paints from. */
_stack_start = ORIGIN(STACK) + LENGTH(STACK);
_stack_end = ORIGIN(STACK);
