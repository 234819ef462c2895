"""The files-and-tasks layer: CSV reading and writing, provenance sidecars, simulation scenarios,
joint trajectories, and the placement of the demo's tasks (as scenarios and trajectories).

It may import the model layer; not the derivations' users above it (native, analysis, ident,
bench, the application).
"""
