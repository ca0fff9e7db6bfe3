/* STM32F411xE (RM0383 section 2.3): 512 KiB flash at 0x08000000, 128 KiB SRAM at 0x20000000. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 512K
  /* The stack takes the first 32 KiB of SRAM, so that an overflow runs off the bottom of SRAM and
     faults instead of growing into the statics, and so that painting and counting it stays cheap. */
  STACK : ORIGIN = 0x20000000, LENGTH = 32K
  RAM   : ORIGIN = 0x20008000, LENGTH = 128K - 32K
}

/* cortex-m-rt: the initial SP, and the low end that the paint-stack feature paints from. */
_stack_start = ORIGIN(STACK) + LENGTH(STACK);
_stack_end = ORIGIN(STACK);
