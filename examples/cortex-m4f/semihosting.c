#include "semihosting.h"

#include <stdint.h>
#include <string.h>

enum { SYS_OPEN = 0x01, SYS_CLOSE = 0x02, SYS_WRITE0 = 0x04, SYS_WRITE = 0x05, SYS_READ = 0x06,
       SYS_EXIT = 0x18, SYS_EXIT_EXTENDED = 0x20 };

static uintptr_t sh_call(uintptr_t op, const void* arg) {
  register uintptr_t r0 __asm("r0") = op;
  register const void* r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void sh_write0(const char* text) { sh_call(SYS_WRITE0, text); }

int sh_open(const char* path, int mode) {
  uintptr_t block[3];
  block[0] = (uintptr_t)path;
  block[1] = (uintptr_t)mode;
  block[2] = strlen(path);
  return (int)sh_call(SYS_OPEN, block);
}

/* SYS_READ and SYS_WRITE return the number of bytes NOT transferred. */
size_t sh_read(int handle, void* buf, size_t n) {
  uintptr_t block[3];
  block[0] = (uintptr_t)handle;
  block[1] = (uintptr_t)buf;
  block[2] = n;
  return n - sh_call(SYS_READ, block);
}

size_t sh_write(int handle, const void* buf, size_t n) {
  uintptr_t block[3];
  block[0] = (uintptr_t)handle;
  block[1] = (uintptr_t)buf;
  block[2] = n;
  return n - sh_call(SYS_WRITE, block);
}

int sh_close(int handle) {
  uintptr_t h = (uintptr_t)handle;
  return (int)sh_call(SYS_CLOSE, &h);
}

/* ADP_Stopped_ApplicationExit (0x20026) with the status as subcode: SYS_EXIT_EXTENDED, which
 * QEMU turns into its own exit status. */
void sh_exit(int status) {
  uintptr_t block[2];
  block[0] = 0x20026u;
  block[1] = (uintptr_t)status;
  sh_call(SYS_EXIT_EXTENDED, block);
  for (;;) sh_call(SYS_EXIT, (const void*)(uintptr_t)0x20026u);
}
