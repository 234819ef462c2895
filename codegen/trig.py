"""Sines and cosines of the inputs, computed together: a pass over CasADi's straight-line bodies.

CasADi writes one libm call per ``sin`` or ``cos`` node (``a3=cos(a2); ... a9=sin(a2);``). GCC
merges a pair into one ``sincos`` only where it sees both calls of the same value in reach (in
``N_inverse_dynamics`` one of five pairs stayed two calls), and even merged, every call is a
call: all vector registers are caller-saved, so the values live across it are spilled. The
angles of a Tricept's dynamics cost about a third of the inverse dynamics' time that way.

This pass gathers every ``sin``/``cos`` whose argument is an input entry (``aN=arg[i]? arg[i][j]
: 0;`` and not overwritten before the call) and computes them at the top of the body by calls
of a helper it emits, :data:`HELPER` (``casadi_sincos_in``): a branch-free loop the compiler
vectorises (Cody-Waite reduction by pi/2 in four parts, FreeBSD msun's sine and cosine kernels
on [-pi/4, pi/4] by Estrin's scheme, rounding by adding 1.5 2^52, quadrant by selects), within
one unit in the last place of libm's values for ``|x| < 100`` and libm's own ``sin``/``cos``
beyond (and for infinities; NaN stays NaN). The entries are read in place from the input array
(a window of LANES entries, or their span up to WIDE), so the vector loads do not wait on
scalar stores; each original call becomes a copy from the helper's output arrays.
Where ``casadi_real`` is float (``TRICEPT_REAL_IS_FLOAT``), the same scheme runs in float on the
wanted lanes only (a single-precision FPU has no vectors to fill): rounding by 1.5 2^23, pi/2 in
three parts, msun's float kernels, the quadrant as an integer, the reduction skipped below pi/4
(where k is 0: bit-identical to the full path); within one ulp of the correctly rounded values
for ``|x| < 100`` (every float there was checked once), libm's ``sinf``/``cosf`` beyond. On a
Cortex-M4F with newlib this takes ``N_fk`` from 854 to 474 instructions. With ``-ffast-math``
(which would undo the rounding trick), where expressions are evaluated in a wider type
(``FLT_EVAL_METHOD`` not 0, e.g. x87), where double or float is not IEEE (``DBL_MANT_DIG`` not
53, ``FLT_MANT_DIG`` not 24), or with ``TRICEPT_LIBM_TRIG`` defined, the helper calls the math
functions instead, for the wanted lanes only and adjacent so that the compiler can merge each
pair; that build is bit-identical to CasADi's code. The choice is made by the preprocessor (the
header's ``TRICEPT_REAL_IS_FLOAT`` and ``<float.h>``), so one source serves every case, stays
C99 and has no invariant condition (MISRA C:2012 rule 14.3); the helper's text is written to
MISRA C:2012 as it stands (codegen/misra.py).

A ``sin`` or ``cos`` of a computed value is left as CasADi wrote it, except that the partner
call of the same value, if any, is moved right behind the first one (into a fresh variable), so
that the compiler can merge the two. Nothing else is touched; a body without trigonometry comes
back unchanged. The pass is a pure function of the text: the same input gives the same bytes.
"""

from __future__ import annotations

import re

HELPER = "casadi_sincos_in"
# Lanes of one helper call: 4 doubles, one 256-bit vector (AVX2; two 128-bit ones elsewhere);
# entries of one input that do not fit in 4 are done by one call over their span, up to WIDE.
# Measured on the dynamics against 8 lanes copied into an array (one 512-bit vector with
# AVX-512) and against windows of 4 or of 6 only: this choice was the best or even everywhere.
LANES = 4
WIDE = 8
# Fewer distinct input angles than this are left to libm's sincos (host, -O3 -march=native: for
# the two angles of the functions of x_p alone the helper was 1.3-1.9x slower than libm; for the
# five of the functions of x, 1.1-2.2x faster).
MIN_INPUTS = 3
# Beyond this |x| the helper defers to libm: the reduction's products are exact while
# k = x 2/pi < 2^20, but its error stays within one ulp of libm's only up to about here.
LIBM_BEYOND = "1e2"

_VAR = r"a\d+"
_TRIG = re.compile(rf"^  ({_VAR})=(sin|cos)\(({_VAR})\);$")
_ASSIGN = re.compile(rf"^  ({_VAR})=(.*);$")
_INPUT = re.compile(r"^arg\[\d+\]\? arg\[\d+\]\[\d+\] : 0$")
_BODY = re.compile(r"^static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, ")
_DECLARATION = re.compile(rf"^  casadi_real {_VAR}(?:, {_VAR})*;$")
_NAME = re.compile(rf"\b{_VAR}\b")

# Where the helper calls libm for every lane: chosen by the preprocessor (one line: the passes
# after this one treat an indented continuation line as a statement). Each macro is tested with
# defined() on the same line before its value is (MISRA C:2012 rule 20.9).
_LIBM_ONLY = " || ".join(("defined(TRICEPT_LIBM_TRIG)", "defined(__FAST_MATH__)", "!defined(FLT_EVAL_METHOD)",
                          "(FLT_EVAL_METHOD != 0)", "!defined(DBL_MANT_DIG)", "(DBL_MANT_DIG != 53)",
                          "!defined(FLT_MANT_DIG)", "(FLT_MANT_DIG != 24)"))

# The helper, emitted once per file before the first body that uses it. Statement lines are
# indented by two spaces like CasADi's, so later passes (fused multiply-add, scalar-generic
# literals and math calls) treat them like the rest of the body; it names no aN variable.
_HELPER_C = f"""
/* sin and cos of x[i] for the lanes i < n set in `used` at once (codegen/trig.py): for
 * double, a branch-free loop the compiler can vectorise, within one ulp of libm's for
 * |x| < {LIBM_BEYOND} and libm's own values beyond; for another casadi_real or with TRICEPT_LIBM_TRIG
 * defined, libm's (the TRICEPT_LIBM_TRIG build is bit-identical to CasADi's code). */
#include <float.h>
static void {HELPER}(const casadi_real* x, int n, unsigned int used, casadi_real* s, casadi_real* c) {{
  unsigned int lane;
  /* The rounding trick needs double arithmetic in double (FLT_EVAL_METHOD 0; not x87) on a
   * casadi_real of IEEE double; the preprocessor picks the path, so a build compiles one. */
#if {_LIBM_ONLY}
  for (lane=0U; lane<(unsigned int)n; ++lane) {{
    if (((used >> lane) & 1U) != 0U) {{
      s[lane]=sin(x[lane]);
      c[lane]=cos(x[lane]);
    }}
  }}
#elif (TRICEPT_REAL_IS_FLOAT != 0)
  /* float (a single-precision FPU has no vectors to fill): the used lanes only; the same scheme in
   * float with the rounding constant 1.5 2^23, pi/2 in parts of 17, 17 and 24 bits (k x part exact
   * for |k| < 128), FreeBSD msun's float kernels (k_sinf.c, k_cosf.c), the quadrant as an integer
   * (branches on a core register: a float compare costs a transfer of the FPU's flags each) */
  for (lane=0U; lane<(unsigned int)n; ++lane) {{
    if (((used >> lane) & 1U) != 0U) {{
      casadi_real k, m, r, z, v, p, q, hz, t, sr, cr, ss, cc;
      int quadrant=0;
      r=x[lane];
      /* below pi/4 (and the bound rounded down) k is 0: the reduction is the identity, skipped */
      if (!(fabs(r)<7.85398e-01)) {{
        k=((x[lane]*6.36619747e-01)+12582912.0)-12582912.0;
        m=k-(4.0*(((k*0.25)+12582912.0)-12582912.0));
        r=((x[lane]-(k*1.57080078e+00))-(k*-4.45445767e-06))-(k*2.56334407e-12);
        /* m in -2..2 is k mod 4; as 0..3: sin(x) = sr, cr, -sr, -cr and cos(x) = cr, -sr, -cr, sr */
        quadrant=(int)m;
        if (quadrant<0) {{
          quadrant+=4;
        }}
      }}
      z=r*r;
      v=z*r;
      /* Horner's scheme: no vectors to fill, and fewer live values than Estrin's (a smaller frame) */
      p=-1.66666666e-01+(z*(8.33332939e-03+(z*(-1.98393349e-04+(z*2.71831149e-06)))));
      sr=r+(v*p);
      /* cos r = 1 - z/2 + q, q = (C0 + 1/2) z + C1 z^2 + C2 z^3 + C3 z^4 */
      q=z*(2.74896900e-09+(z*(4.16666233e-02+(z*(-1.38867637e-03+(z*2.43904487e-05))))));
      hz=0.5*z;
      t=1.0-hz;
      cr=t+(((1.0-t)-hz)+q);
      ss=((quadrant==1) || (quadrant==3)) ? cr : sr;
      cc=((quadrant==1) || (quadrant==3)) ? sr : cr;
      s[lane]=(quadrant>=2) ? -ss : ss;
      c[lane]=((quadrant==1) || (quadrant==2)) ? -cc : cc;
      if (!(fabs(x[lane])<{LIBM_BEYOND}) && (x[lane]==x[lane])) {{
        s[lane]=sin(x[lane]);
        c[lane]=cos(x[lane]);
      }}
    }}
  }}
#else
  int i;
  for (i=0; i<n; ++i) {{
    casadi_real k, m, r, z, v, w, p, q, hz, t, sr, cr, ss, cc;
    /* k = x 2/pi and m = k - 4 round(k/4), both rounded to nearest by adding 1.5 2^52 */
    k=((x[i]*6.3661977236758138e-01)+6755399441055744.0)-6755399441055744.0;
    m=k-(4.0*(((k*0.25)+6755399441055744.0)-6755399441055744.0));
    r=(((x[i]-(k*1.5707963267341256e+00))-(k*6.077100506303966e-11))-(k*2.0222662487111665e-21))
      -(k*8.4784276603689e-32);
    z=r*r;
    v=z*r;
    w=z*z;
    /* the kernels' polynomials in z by Estrin's scheme (shorter dependency chains than Horner's) */
    p=(-1.6666666666666632e-01+(z*8.33333333332249e-03))+(w*((-1.984126982985795e-04+(z*2.7557313707070068e-06))
      +(w*(-2.5050760253406863e-08+(z*1.58969099521155e-10)))));
    sr=r+(v*p);
    q=w*((4.16666666666666e-02+(z*-1.388888888887411e-03))+(w*((2.480158728947673e-05+(z*-2.7557314351390663e-07))
      +(w*(2.087572321298175e-09+(z*-1.1359647557788195e-11))))));
    hz=0.5*z;
    t=1.0-hz;
    cr=t+(((1.0-t)-hz)+q);
    /* m in -2..2 is k mod 4: sin(x) = sr, cr, -sr, -cr and cos(x) = cr, -sr, -cr, sr for 0, 1, 2, 3 */
    ss=((m==1.0) || (m==-1.0)) ? cr : sr;
    cc=((m==1.0) || (m==-1.0)) ? sr : cr;
    s[i]=((m==2.0) || (m==-2.0) || (m==-1.0)) ? -ss : ss;
    c[i]=((m==1.0) || (m==2.0) || (m==-2.0)) ? -cc : cc;
  }}
  for (lane=0U; lane<(unsigned int)n; ++lane) {{
    if (((((used >> lane) & 1U) != 0U) && !(fabs(x[lane])<{LIBM_BEYOND})) && (x[lane]==x[lane])) {{
      s[lane]=sin(x[lane]);
      c[lane]=cos(x[lane]);
    }}
  }}
#endif
}}
"""


def _bodies(lines: list[str]) -> list[tuple[int, int]]:
    """(first statement line, closing line) of each ``casadi_fN`` body."""
    out = []
    for i, line in enumerate(lines):
        if _BODY.match(line):
            end = i + 1
            while not lines[end].startswith("}"):
                end += 1
            out.append((i + 1, end))
    return out


_INPUT_INDEX = re.compile(r"^arg\[(\d+)\]\? arg\[\d+\]\[(\d+)\] : 0$")
_SIGNATURE = re.compile(r"^/\* \w+:\((.*)\)->\(.*\) \*/$")
_PORT = re.compile(r"^\w+(?:\[(\d+)(?:x(\d+))?\])?$")


def _input_sizes(comment: str) -> dict[int, int]:
    """Number of entries of each dense input, from CasADi's ``/* f:(x[6],R[3x3])->(...) */``."""
    m = _SIGNATURE.match(comment)
    sizes = {}
    for k, port in enumerate(m.group(1).split(",") if m and m.group(1) else []):
        p = _PORT.match(port)
        if p:
            sizes[k] = int(p.group(1) or 1) * int(p.group(2) or 1)
    return sizes


def _batches(inputs: list, sizes: dict[int, int]) -> tuple[dict, list]:
    """Helper calls for the trigonometric inputs: ``({source: (call, lane)}, [(pointer, lanes,
    used-lane mask, copied expressions or None)])``. The entries wanted of an input are read in
    place (inputs are never written, and reading them in place spares the compiler a store-to-
    vector-load round trip) by as few calls as possible: one window of LANES entries if they
    fit in one, else one call over their whole span up to WIDE entries, else windows of WIDE.
    Entries of an input too short for a window (or of unknown size) are copied into arrays of
    LANES."""
    lane, batches, by_input, rest = {}, [], {}, []
    for src in inputs:
        k, m = (int(g) for g in _INPUT_INDEX.match(src[1]).groups())
        if sizes.get(k, 0) >= LANES:
            by_input.setdefault(k, []).append((m, src))
        else:
            rest.append(src)
    for k, items in sorted(by_input.items()):
        pending = sorted(items)
        while pending:
            first, span = pending[0][0], pending[-1][0] - pending[0][0] + 1
            n = LANES if span <= LANES else min(span, WIDE)
            o = min(first, sizes[k] - n)
            inside = [item for item in pending if item[0] < o + n]
            for m, src in inside:
                lane[src] = (len(batches), m - o)
            batches.append((f"arg[{k}] ? arg[{k}]+{o} : tricept_zero", n, sum(1 << (m - o) for m, _ in inside), None))
            pending = pending[len(inside):]
    for first in range(0, len(rest), LANES):
        chunk = rest[first:first + LANES]
        for i, src in enumerate(chunk):
            lane[src] = (len(batches), i)
        batches.append((f"tricept_x{len(batches)}", LANES, (1 << len(chunk)) - 1, [src[1] for src in chunk]))
    return lane, batches


def _share(lines: list[str], start: int, end: int, fresh: list[int]) -> tuple[list[str], list[str], list[str]]:
    """The body ``lines[start:end]`` rewritten, the declarations it needs added and the
    statements that go right after the declarations (the helper's calls)."""
    body = lines[start:end]
    sizes = _input_sizes(lines[start - 2]) if start >= 2 else {}
    last_write: dict[str, int] = {}
    # For each trig call: its line, target, function and the source of its argument: the input
    # expression (available anywhere) or (variable, line of its last write).
    calls = []
    for k, line in enumerate(body):
        m = _TRIG.match(line)
        if m:
            target, fn, var = m.groups()
            w = last_write.get(var)
            src = None
            if w is not None:
                a = _ASSIGN.match(body[w])
                if a and _INPUT.match(a.group(2)):
                    src = ("input", a.group(2))
            calls.append((k, target, fn, src if src else ("value", var, w), ("value", var, w)))
        a = _ASSIGN.match(line)
        if a:
            last_write[a.group(1)] = k
    if not calls:
        return body, [], []
    inputs = sorted({c[3] for c in calls if c[3][0] == "input"}, key=lambda s: min(c[0] for c in calls if c[3] == s))
    if len(inputs) < MIN_INPUTS:
        # Too few angles to fill a vector: libm's sincos (each pair made adjacent) is faster.
        calls = [(k, t, fn, value, value) for k, t, fn, _, value in calls]
        inputs = []
    new = list(body)
    decls: list[str] = []
    top: list[str] = []
    if inputs:
        lane, batches = _batches(inputs, sizes)
        for c in calls:
            if c[3][0] == "input":
                b, i = lane[c[3]]
                new[c[0]] = f"  {c[1]}=tricept_{c[2][0]}{b}[{i}];"
        arrays = []
        for b, (source, n, used, copied) in enumerate(batches):
            if copied is not None:
                arrays.append(f"tricept_x{b}[{n}]")
                top += [f"  tricept_x{b}[{i}]={expr};" for i, expr in enumerate(copied)]
                top += [f"  tricept_x{b}[{i}]=0;" for i in range(len(copied), n)]
            top.append(f"  {HELPER}({source}, {n}, {used}, tricept_s{b}, tricept_c{b});")
            arrays += [f"tricept_s{b}[{n}]", f"tricept_c{b}[{n}]"]
        decls.append(f"  casadi_real {', '.join(arrays)};")
        if any(copied is None for *_, copied in batches):
            size = max(n for _, n, _, copied in batches if copied is None)
            decls.append(f"  static const casadi_real tricept_zero[{size}] = {{0}};")
    # Computed arguments: put the partner call right behind the first one.
    by_value: dict[tuple, list] = {}
    for c in calls:
        if c[3][0] == "value":
            by_value.setdefault(c[3], []).append(c)
    extra_vars = []
    for src, group in by_value.items():
        first = group[0]
        partner = next((c for c in group[1:] if c[2] != first[2]), None)
        if partner is None or partner[0] == first[0] + 1:
            continue
        var = f"a{fresh[0]}"
        fresh[0] += 1
        extra_vars.append(var)
        arg = src[1]
        # The first call may overwrite its own argument (a2=sin(a2)): read it before.
        new[first[0]] = f"  {var}={partner[2]}({arg});\n{new[first[0]]}"
        for c in group:
            if c[2] == partner[2] and c is not first:
                new[c[0]] = f"  {c[1]}={var};"
    if extra_vars:
        decls.append(f"  casadi_real {', '.join(extra_vars)};")
    return "\n".join(new).split("\n"), decls, top


def share_trig(code: str) -> str:
    """``code`` (one file of CasADi's generated C) with its trigonometry of inputs computed by
    :data:`HELPER` and the remaining sin/cos pairs made adjacent; unchanged if there is none."""
    lines = code.split("\n")
    used = {int(n[1:]) for n in _NAME.findall(code)}
    fresh = [max(used, default=-1) + 1]
    out: list[str] = []
    done = 0
    helper_needed_at = None
    for start, end in _bodies(lines):
        body, decls, top = _share(lines, start, end, fresh)
        # Declarations go after the body's own (the unused-argument casts and CasADi's list).
        k = 0
        while k < len(body) and (body[k].startswith("  (void)") or _DECLARATION.match(body[k])):
            k += 1
        body = body[:k] + decls + top + body[k:]
        out += lines[done:start] + body
        done = end
        if any(HELPER + "(" in line for line in body) and helper_needed_at is None:
            helper_needed_at = start - 1  # the body's opening line, in `lines`
    out += lines[done:]
    if helper_needed_at is None:
        return "\n".join(out)
    # The helper goes before the comment line that precedes the first body that calls it.
    opening = lines[helper_needed_at]
    at = out.index(opening)
    if at > 0 and out[at - 1].startswith("/*"):
        at -= 1
    return "\n".join(out[:at] + _HELPER_C.lstrip("\n").split("\n") + out[at:])
