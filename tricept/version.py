"""The toolchain's version, stamped into every generated file (bottom layer: imports nothing)."""

__version__ = "0.2.0"
