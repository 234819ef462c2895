/* The platform on the Cortex-M4F under QEMU mps2-an386: inputs by semihosting file I/O, text by
 * SYS_WRITE0, the instruction counter from SysTick on the processor clock. */
#include "platform.h"
#include "semihosting.h"

#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)

static int input = -1;

void plat_init(void) {
  /* SysTick: 24-bit down-counter on the processor clock, no interrupt, free running. */
  SYST_RVR = 0x00FFFFFFu;
  SYST_CVR = 0;
  SYST_CSR = 5u; /* ENABLE | CLKSOURCE (processor clock) */
}

int plat_open(const char* path) {
  input = sh_open(path, SH_MODE_RB);
  return input >= 0 ? 0 : -1;
}

int plat_read(void* buf, size_t n) { return input >= 0 && sh_read(input, buf, n) == n ? 0 : -1; }

void plat_puts(const char* text) { sh_write0(text); }

uint32_t plat_counter(void) { return SYST_CVR; }

uint32_t plat_ticks(uint32_t start, uint32_t end) { return (start - end) & 0x00FFFFFFu; }
