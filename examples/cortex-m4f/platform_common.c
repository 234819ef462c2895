#include <string.h>

#include "platform.h"

char* plat_fmt_str(char* out, const char* s) {
  while (*s) *out++ = *s++;
  *out = 0;
  return out;
}

char* plat_fmt_uint(char* out, unsigned long v) {
  char tmp[24];
  int n = 0;
  do {
    tmp[n++] = (char)('0' + v % 10);
    v /= 10;
  } while (v);
  while (n) *out++ = tmp[--n];
  *out = 0;
  return out;
}

char* plat_fmt_int(char* out, long v) {
  if (v < 0) {
    *out++ = '-';
    return plat_fmt_uint(out, (unsigned long)(-(v + 1)) + 1u);
  }
  return plat_fmt_uint(out, (unsigned long)v);
}

char* plat_fmt_hex(char* out, const void* value, size_t size) {
  uint64_t bits = 0;
  int i;
  if (size == 4) {
    uint32_t b;
    memcpy(&b, value, 4);
    bits = b;
  } else {
    memcpy(&bits, value, 8);
  }
  for (i = (int)(2 * size) - 1; i >= 0; --i) *out++ = "0123456789abcdef"[(bits >> (4 * i)) & 0xFu];
  *out = 0;
  return out;
}

uint32_t plat_calibrate(void) {
  uint32_t c0, c1;
  c0 = plat_counter();
  __asm volatile(".rept 1000\n\tnop\n\t.endr" ::: "memory");
  c1 = plat_counter();
  return plat_ticks(c0, c1);
}

void plat_put_calibration(char* line) {
  uint32_t c0, c1;
  char* p;
  c0 = plat_counter();
  c1 = plat_counter();
  p = plat_fmt_str(line, "calib ");
  p = plat_fmt_uint(p, plat_ticks(c0, c1));
  p = plat_fmt_str(p, " ");
  p = plat_fmt_uint(p, plat_calibrate());
  plat_fmt_str(p, "\n");
  plat_puts(line);
}
