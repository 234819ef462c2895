"""The spine: model file -> derivation -> rendered C tree (in memory)."""

from __future__ import annotations

from pathlib import Path

from codegen.emit import render
from derive.functions import build_function, function_specs
from tricept.model import Model, load_model


def render_model(model: Model, fma: bool = True) -> dict[str, str]:
    """Derive every function of the spec's table for ``model`` and render its C tree
    (``fma``: see :func:`codegen.emit.render`)."""
    return render(model, [(spec, build_function(model, spec)) for spec in function_specs()], fma=fma)


def render_model_file(path: str | Path | None) -> tuple[Model, dict[str, str]]:
    model = load_model(path)
    return model, render_model(model)
