"""One layout of CasADi's generated C across the CasADi versions tricept supports.

pyproject.toml allows a range of CasADi versions (``SUPPORTED``) so that tricept can share an
environment with other CasADi tools. Within the range the function bodies CasADi writes are the
same; only its boilerplate moved between versions:

- 3.8 writes a configuration block (``N_casadi_version``, ``N_casadi_int_size``,
  ``N_casadi_real_size``) after the symbol-export macros; 3.7 does not, so it is written here
  in 3.8's words, with the running version's numbers;
- 3.7 writes ``N_alloc_mem``, ``N_init_mem`` and ``N_free_mem``, which are no-ops for an SX
  Function (and would trip ``-Wunused-parameter``); 3.8 does not, so they are dropped here.

After this, the rest is CasADi's own work: for most functions two supported versions give
files that differ only in the version they are stamped with (``restamp``); where the versions'
common-subexpression passes differ, the bodies compute the same values in another order
(tests/codegen/test_casadi_range.py evaluates both). A layout that matches neither shape fails
loudly: a new CasADi must be looked at, not silently accepted.
"""

from __future__ import annotations

import re

# The ends of the supported range, both tested by tests/codegen/test_casadi_range.py.
SUPPORTED = ("3.7.0", "3.8.2")

_EXPORT_END = "    #define CASADI_SYMBOL_EXPORT\n  #endif\n#endif\n\n"
_CONFIG_HEAD = "/* Configuration this file was compiled with */\n"


def _version_numbers(version: str) -> tuple[int, int, int]:
    m = re.match(r"^(\d+)\.(\d+)\.(\d+)", version)
    if not m:
        raise RuntimeError(f"cannot read a CasADi version from {version!r}")
    return int(m.group(1)), int(m.group(2)), int(m.group(3))


def _config_block(name: str, version: str) -> str:
    major, minor, patch = _version_numbers(version)
    return (f"{_CONFIG_HEAD}"
            f"CASADI_SYMBOL_EXPORT void {name}_casadi_version(int* major, int* minor, int* patch) {{\n"
            f"  *major = {major};\n  *minor = {minor};\n  *patch = {patch};\n}}\n"
            f"CASADI_SYMBOL_EXPORT int {name}_casadi_int_size(void) {{ return (int) sizeof(casadi_int); }}\n"
            f"CASADI_SYMBOL_EXPORT int {name}_casadi_real_size(void) {{ return (int) sizeof(casadi_real); }}\n\n")


def one_layout(code: str, name: str, version: str) -> str:
    """CasADi's code for Function ``name`` in the layout of CasADi 3.8, whatever supported
    ``version`` wrote it."""
    for ret, fn, params, body in (("int", "alloc_mem", "void", "  return 0;\n"),
                                  ("int", "init_mem", "int mem", "  return 0;\n"),
                                  ("void", "free_mem", "int mem", "")):
        code = code.replace(f"CASADI_SYMBOL_EXPORT {ret} {name}_{fn}({params}) {{\n{body}}}\n\n", "")
        if f"{name}_{fn}(" in code:
            raise RuntimeError(f"{name}: CasADi {version} writes a {fn} that is not a no-op; "
                               f"supported versions are {SUPPORTED[0]} to {SUPPORTED[1]}")
    if _CONFIG_HEAD not in code:
        # 3.8 writes it after the symbol-export block and CasADi's helpers (casadi_sq, ...),
        # right before the first sparsity pattern.
        at = code.find("static const casadi_int casadi_s")
        if code.count(_EXPORT_END) != 1 or at < code.index(_EXPORT_END):
            raise RuntimeError(f"{name}: unexpected CasADi {version} code layout (symbol-export block)")
        code = code[:at] + _config_block(name, version) + code[at:]
    return code


def restamp(text: str, running: str, stamped: str) -> str:
    """``text`` generated with CasADi ``running`` as if ``stamped`` had generated it: the file
    stamp, the header's ``*_CASADI_VERSION`` macro and the configuration block's numbers."""
    if running == stamped:
        return text
    text = text.replace(f" with CasADi {running}\n", f" with CasADi {stamped}\n")
    text = re.sub(rf'(#define \w+_CASADI_VERSION ")({re.escape(running)})(")', rf"\g<1>{stamped}\g<3>", text)
    old, new = _version_numbers(running), _version_numbers(stamped)
    block_old = "".join(f"  *{k} = {v};\n" for k, v in zip(("major", "minor", "patch"), old))
    block_new = "".join(f"  *{k} = {v};\n" for k, v in zip(("major", "minor", "patch"), new))
    return text.replace(block_old, block_new)


_STAMP = re.compile(r'#define \w+_CASADI_VERSION "([^"]+)"')


def stamped_version(header_text: str) -> str | None:
    """The CasADi version a generated header says its tree was generated with."""
    m = _STAMP.search(header_text)
    return m.group(1) if m else None
