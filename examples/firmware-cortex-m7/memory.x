/* QEMU mps2-an500 (Cortex-M7): ZBT SSRAM1 at 0 holds code, SSRAM2/3 at
   0x2000_0000 hold data. RAM is cut to the design's 512 KiB budget, so a
   build that needs more fails to link instead of passing unnoticed. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 512K
}
