/* A minimal start-up for the C example on QEMU's mps2-an386 (a Cortex-M4F): the vector table,
   .data copied and .bss zeroed, the FPU enabled, main() run, and semihosting for the output
   and the exit code. On a board, its vendor's start-up file (STM32Cube, PlatformIO) does the
   first three, and SystemInit() usually enables the FPU. */
#include <stdint.h>
extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _stack_top[];
int main(void);
void semihost_exit(int code);
void reset_handler(void) {
    for (uint32_t *s = _sidata, *d = _sdata; d < _edata;) *d++ = *s++;
    for (uint32_t *d = _sbss; d < _ebss;) *d++ = 0;
    /* The FPU is off at reset: give CP10 and CP11 full access before any float instruction. */
    *(volatile uint32_t *)0xE000ED88 |= 0xFu << 20;
    __asm volatile("dsb\n\tisb" ::: "memory");
    semihost_exit(main());
}
static int semihost(int op, void *arg) {
    register int r0 __asm("r0") = op;
    register void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
void semihost_puts(const char *s) { semihost(0x04, (void *)s); }
void semihost_exit(int code) {
    uint32_t block[2] = {0x20026u, (uint32_t)code};
    semihost(0x20, block);
    for (;;) {}
}
__attribute__((section(".vectors"), used)) static void (*const vectors[2])(void) = {
    (void (*)(void))_stack_top, reset_handler};
