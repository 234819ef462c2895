/* The platform on a host: stdio, no counter. */
#include <stdio.h>

#include "platform.h"

static FILE* input;

void plat_init(void) {}

int plat_open(const char* path) { return (input = fopen(path, "rb")) != NULL ? 0 : -1; }

int plat_read(void* buf, size_t n) { return input && fread(buf, 1, n, input) == n ? 0 : -1; }

void plat_puts(const char* text) { fputs(text, stdout); }

uint32_t plat_counter(void) { return 0; }

uint32_t plat_ticks(uint32_t start, uint32_t end) { return start - end; }
