/* mps2-an386 (Cortex-M4): code in SSRAM1, data in SSRAM2. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
