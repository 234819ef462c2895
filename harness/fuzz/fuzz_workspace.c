/* th_workspace_eval on any poses: TH_OK only with every output finite (no NaN is ever written:
 * TH_WS_UNDEFINED marks what could not be computed) and integer flags; on an error nothing is
 * written. */
#include "fuzz.h"

#define SENTINEL TH_R(12345.0)
#define MAX_POSES 4

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fz_input in = {data, size};
  const th_real home[6] = TM_MACRO(HOME_INIT);
  th_real x[6 * MAX_POSES], out[TH_WS_COLUMNS * MAX_POSES];
  long n;
  int k, i;
  th_status st;

  n = fz_byte(&in) % (MAX_POSES + 1);
  for (k = 0; k < MAX_POSES; ++k) fz_reals(&in, x + 6 * k, home, TH_R(0.5), 6);
  for (i = 0; i < TH_WS_COLUMNS * MAX_POSES; ++i) out[i] = SENTINEL;
  st = th_workspace_eval(n, x, out);
  FZ_KNOWN_STATUS(st);
  if (st != TH_OK) {
    if (st != TH_E_GENERATED)
      for (i = 0; i < TH_WS_COLUMNS * MAX_POSES; ++i) FZ_REQUIRE(out[i] == SENTINEL, "out written on error");
    return 0;
  }
  for (k = 0; k < n; ++k) {
    const th_real* row = out + TH_WS_COLUMNS * k;
    FZ_REQUIRE(th_all_finite(row, TH_WS_COLUMNS), "non-finite workspace output with TH_OK");
    FZ_REQUIRE(row[TH_WS_FLAGS] == (th_real)(int)row[TH_WS_FLAGS] && row[TH_WS_FLAGS] >= 0 && row[TH_WS_FLAGS] < 32,
               "flags not a small integer");
  }
  for (i = TH_WS_COLUMNS * (int)n; i < TH_WS_COLUMNS * MAX_POSES; ++i) FZ_REQUIRE(out[i] == SENTINEL, "written past n");
  return 0;
}
