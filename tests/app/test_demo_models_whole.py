"""The whole ``tricept demo`` (derive, generate, build with its C tests, CLDK, push task, plots)
on two of the models that tests/app/test_demo_models.py draws in the same session: the first with a
home on the wrist's singular set and the first hanging one (or the first others)."""

from __future__ import annotations

import time

from tests.app.test_demo_models import N_WHOLE, _check_run, placed_models, session_seed
from tricept import demo
from tricept.io.csvio import read_numeric_csv

# Enough draws that the wanted kinds are among them (placing one takes about 0.1 s).
POOL = 12


def test_the_whole_demo_runs_on_drawn_models(tmp_path):
    seed = session_seed()
    print(f"\nTRICEPT_DEMO_MODELS_SEED={seed}")
    pool = placed_models(seed, POOL)
    chosen = []
    for key, value in (("home", "singular"), ("gravity", "hanging"), ("home", "none")):
        for entry in pool:
            if entry[4][key] == value and entry not in chosen and len(chosen) < N_WHOLE:
                chosen.append(entry)
                break
    chosen += [e for e in pool if e not in chosen][:N_WHOLE - len(chosen)]
    for index, text, model, placed, drawn in chosen:
        t = time.perf_counter()
        path = tmp_path / f"m{index}.toml"
        path.write_text(text)
        out = tmp_path / f"out{index}"
        assert demo.run_demo(str(path), out) == 0
        names, rows = read_numeric_csv(out / "push.csv")
        _check_run(model, placed.scenario, {n: rows[:, i] for i, n in enumerate(names)})
        print(f"  whole demo {time.perf_counter() - t:5.2f} s {drawn}")
