"""One result per model for the derivation steps that several generated functions share.

The exact-rational steps (the chain's inertial forms, its regrouping, the base-parameter
candidates) take most of a model's derivation time and were computed again for each function
that needs them (a dozen times per ``generate``). They are pure functions of the model's values,
so they are kept by :func:`tricept.model.cache_key` (equal values, equal key; a changed model
misses). The results are shared: callers treat them as read-only (every step that transforms
links returns new ones, :func:`dataclasses.replace`)."""

from __future__ import annotations

import functools
from typing import Callable, TypeVar

from tricept.model import Model, cache_key

T = TypeVar("T")

# Models kept per function: a session derives a handful (a test run: the shipped, the asymmetric
# and a few drawn ones at a time); the oldest goes first.
KEPT_MODELS = 8


def per_model(fn: Callable[..., T]) -> Callable[..., T]:
    """``fn(model, *args, **kwargs)`` (hashable arguments), computed once per model value and
    arguments."""
    store: dict[tuple, T] = {}

    @functools.wraps(fn)
    def wrapper(model: Model, *args, **kwargs):
        key = (cache_key(model), args, tuple(sorted(kwargs.items())))
        if key not in store:
            if len(store) >= KEPT_MODELS * 4:
                store.pop(next(iter(store)))
            store[key] = fn(model, *args, **kwargs)
        return store[key]

    wrapper.cache_clear = store.clear  # type: ignore[attr-defined]
    return wrapper
