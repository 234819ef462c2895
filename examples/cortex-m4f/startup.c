/* Startup for the Cortex-M4F firmware on QEMU's mps2-an386: vector table, reset handler, fault
 * handlers. The reset handler enables the FPU first (CPACR: full access to CP10 and CP11; no FP
 * instruction may run before), copies .data from its load image, zeroes .bss, calls main and
 * ends the run through semihosting with main's return value. */
#include <stdint.h>

#include "semihosting.h"

extern uint32_t __data_load, __data_start, __data_end, __bss_start, __bss_end, __stack_top;
int main(void);

#define SCB_CPACR (*(volatile uint32_t*)0xE000ED88u)
#define SCB_CFSR (*(volatile uint32_t*)0xE000ED28u)

void Reset_Handler(void);
void Fault_Handler(void);
void Default_Handler(void);

void Reset_Handler(void) {
  uint32_t *src, *dst;
  SCB_CPACR |= (0xFu << 20); /* CP10, CP11: full access */
  __asm volatile("dsb\n\tisb" ::: "memory");
  for (src = &__data_load, dst = &__data_start; dst < &__data_end;) *dst++ = *src++;
  for (dst = &__bss_start; dst < &__bss_end;) *dst++ = 0;
  sh_exit(main());
}

static void put_hex(char* out, uint32_t v) {
  int i;
  for (i = 7; i >= 0; --i, v >>= 4) out[i] = "0123456789abcdef"[v & 0xFu];
}

/* Any fault ends the run with status 3 and the fault status register, so a test sees it. */
void Fault_Handler(void) {
  char msg[] = "fault: CFSR 0x00000000\n";
  put_hex(msg + 14, SCB_CFSR);
  sh_write0(msg);
  sh_exit(3);
}

void Default_Handler(void) {
  sh_write0("unexpected interrupt\n");
  sh_exit(3);
}

typedef void (*vector)(void);

/* Initial stack pointer, then the 15 system exceptions; no device interrupt is enabled. */
__attribute__((section(".isr_vector"), used)) static const vector vectors[16] = {
    (vector)(uintptr_t)&__stack_top,
    Reset_Handler,
    Default_Handler, /* NMI */
    Fault_Handler,   /* HardFault */
    Fault_Handler,   /* MemManage */
    Fault_Handler,   /* BusFault */
    Fault_Handler,   /* UsageFault */
    0, 0, 0, 0,
    Default_Handler, /* SVCall */
    Default_Handler, /* DebugMonitor */
    0,
    Default_Handler, /* PendSV */
    Default_Handler, /* SysTick (its interrupt stays disabled: the counter is only read) */
};
