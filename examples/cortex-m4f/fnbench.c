/* Instructions and stack of each generated function on the Cortex-M4F under QEMU. The table of
 * functions and their input values (fnbench_table.h) is written by tricept/mcu.py for the model
 * being measured; each function is called through CasADi's standard interface on each input
 * state, with the stack painted before and the counter read around the call.
 *
 * Output: "calib <ticks of an empty reading> <ticks of 1000 nops>", then per call
 *   fn <name> <state> <ticks> <ticks empty> <stack bytes> <outputs as hex bits...>
 * and "done <calls>". */
#include <stdint.h>

#include "fnbench_table.h"
#include "platform.h"

int main(void) {
  static char line[64 + 17 * FNBENCH_MAX_OUT];
  static casadi_real out[FNBENCH_MAX_OUT];
  static casadi_int iw[FNBENCH_SZ_IW];
  static casadi_real w[FNBENCH_SZ_W];
  const casadi_real* arg[FNBENCH_SZ_ARG];
  casadi_real* res[FNBENCH_SZ_RES];
  uint32_t c0, c1, e0, e1;
  long calls = 0;
  int f, s, i;
  char* p;

  plat_init();
  plat_put_calibration(line);

  for (f = 0; f < FNBENCH_N_FUNCTIONS; ++f) {
    const fnbench_entry* e = &fnbench_entries[f];
    for (s = 0; s < FNBENCH_N_STATES; ++s) {
      const casadi_real* in = e->inputs + s * e->total_in;
      uintptr_t sp;
      size_t stack;
      int st, n = 0;
      for (i = 0; i < e->n_in; ++i) {
        arg[i] = in;
        in += e->nnz_in[i];
      }
      for (i = 0; i < e->n_out; ++i) {
        res[i] = out + n;
        n += e->nnz_out[i];
      }
      sp = plat_stack_paint();
      c0 = plat_counter();
      st = e->fn(arg, res, iw, w, 0);
      c1 = plat_counter();
      stack = plat_stack_used(sp);
      e0 = plat_counter();
      e1 = plat_counter();
      p = plat_fmt_str(line, st == 0 ? "fn " : "fnerror ");
      p = plat_fmt_str(p, e->name);
      p = plat_fmt_str(p, " ");
      p = plat_fmt_int(p, s);
      p = plat_fmt_str(p, " ");
      p = plat_fmt_uint(p, plat_ticks(c0, c1));
      p = plat_fmt_str(p, " ");
      p = plat_fmt_uint(p, plat_ticks(e0, e1));
      p = plat_fmt_str(p, " ");
      p = plat_fmt_uint(p, (unsigned long)stack);
      for (i = 0; i < n; ++i) {
        p = plat_fmt_str(p, " ");
        p = plat_fmt_hex(p, &out[i], sizeof out[i]);
      }
      plat_fmt_str(p, "\n");
      plat_puts(line);
      ++calls;
    }
  }
  p = plat_fmt_str(line, "done ");
  p = plat_fmt_int(p, calls);
  plat_fmt_str(p, "\n");
  plat_puts(line);
  return 0;
}
