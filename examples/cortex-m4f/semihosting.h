/* Arm semihosting (the "bkpt 0xab" interface on M-profile), the few calls the firmware needs.
 * QEMU serves them with -semihosting-config enable=on,target=native: the console is QEMU's
 * standard output, files are the host's, relative to QEMU's working directory. */
#ifndef SEMIHOSTING_H
#define SEMIHOSTING_H

#include <stddef.h>

void sh_write0(const char* text);                        /* SYS_WRITE0: a NUL-terminated string */
int sh_open(const char* path, int mode);                 /* SYS_OPEN: a handle, or -1 */
size_t sh_read(int handle, void* buf, size_t n);         /* SYS_READ: bytes read */
size_t sh_write(int handle, const void* buf, size_t n);  /* SYS_WRITE: bytes written */
int sh_close(int handle);                                /* SYS_CLOSE */
void sh_exit(int status) __attribute__((noreturn));      /* SYS_EXIT(_EXTENDED): ends QEMU with status */

#define SH_MODE_RB 1 /* fopen "rb" */
#define SH_MODE_WB 5 /* fopen "wb" */

#endif
