"""``tricept demo``: the main job end to end on a model (shipped by default).

Derive and generate the C, build the harness against it and run its C tests, then print a
summary. Everything lands in ``out/``.
"""

from __future__ import annotations

import time
from pathlib import Path

from codegen.tree import write_tree
from derive.functions import build_function, function_specs
from codegen.emit import render
from tricept.build import build_harness, run_ctest
from tricept.model import load_model


def _step(message: str) -> float:
    print(f"[demo] {message}", flush=True)
    return time.perf_counter()


def run_demo(model_path: str | None, out: Path) -> int:
    t0 = _step("deriving the model symbolically (CasADi)")
    model = load_model(model_path)
    built = [(spec, build_function(model, spec)) for spec in function_specs()]
    t1 = _step(f"derived {len(built)} functions in {time.perf_counter() - t0:.2f} s; generating C")
    generated = out / "generated_c"
    write_tree(render(model, built), generated)
    t2 = _step(f"wrote {generated} in {time.perf_counter() - t1:.2f} s; building the harness (CMake)")
    build = build_harness(model, generated, out / "build")
    run_ctest(build)
    _step(f"built {build} and passed its C tests in {time.perf_counter() - t2:.2f} s")
    print(f"\nModel '{model.name}' (sha256 {model.sha256[:12]}): generated functions")
    print(f"  {'function':<28} {'instructions':>12} {'inputs':<22} outputs")
    for spec, f in built:
        ins = ", ".join(f"{p.name}[{p.rows}x{p.cols}]" for p in spec.inputs)
        outs = ", ".join(f"{p.name}[{p.rows}x{p.cols}]" for p in spec.outputs)
        print(f"  {f.name():<28} {f.n_instructions():>12} {ins:<22} {outs}")
    return 0
