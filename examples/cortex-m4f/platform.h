/* What the replay and the function benchmark need from where they run: a file of inputs, a line
 * of text out, an instruction counter and a stack high-water mark. platform_m4f.c implements it
 * on the Cortex-M4F under QEMU (semihosting, SysTick, stack painting), platform_host.c on a
 * host with stdio (no counter: the host build is for comparing numbers, not for measuring). */
#ifndef PLATFORM_H
#define PLATFORM_H

#include <stddef.h>
#include <stdint.h>

/* Starts the counter. */
void plat_init(void);
/* Opens the input file (the host build takes it from argv[1]); 0 on success. */
int plat_open(const char* path);
/* Reads exactly n bytes; 0 on success. */
int plat_read(void* buf, size_t n);
void plat_puts(const char* text);

/* A free-running counter and the ticks between two of its readings (0 on the host). Under
 * QEMU's -icount, ticks are proportional to executed instructions: see tricept/mcu.py. */
uint32_t plat_counter(void);
uint32_t plat_ticks(uint32_t start, uint32_t end);
/* Ticks of a block of exactly 1000 instructions (nop), counter readings included: with the
 * ticks of an empty reading, the instructions per tick. */
uint32_t plat_calibrate(void);
/* Prints "calib <ticks of an empty reading> <ticks of 1000 nop>\n" through line (>= 48 chars). */
void plat_put_calibration(char* line);

/* Paints the free stack below the caller's stack pointer; plat_stack_used then gives the
 * deepest use below that pointer since (0 on the host). */
#if defined(__arm__)
extern uint32_t __stack_limit;
#define PLAT_STACK_PATTERN 0x5AA5C33Cu
static inline __attribute__((always_inline)) uintptr_t plat_stack_paint(void) {
  uintptr_t sp;
  volatile uint32_t* p = &__stack_limit;
  __asm volatile("mov %0, sp" : "=r"(sp));
  while ((uintptr_t)p < sp) *p++ = PLAT_STACK_PATTERN;
  return sp;
}
static inline size_t plat_stack_used(uintptr_t sp) {
  const volatile uint32_t* p = &__stack_limit;
  while ((uintptr_t)p < sp && *p == PLAT_STACK_PATTERN) ++p;
  return (size_t)(sp - (uintptr_t)p);
}
#else
static inline uintptr_t plat_stack_paint(void) { return 0; }
static inline size_t plat_stack_used(uintptr_t sp) { (void)sp; return 0; }
#endif

/* Formatting without printf (no heap, no double code in a float firmware). */
char* plat_fmt_str(char* out, const char* s);
char* plat_fmt_uint(char* out, unsigned long v);
char* plat_fmt_int(char* out, long v);
char* plat_fmt_hex(char* out, const void* value, size_t size); /* the bits of a float or double, as hex */

#endif
