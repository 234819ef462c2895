"""The identification layer: excitation trajectories, the identification of inertial parameters
from logs, physical consistency and the signal processing they need.

It may import every layer below it, analysis included (for plots); not bench or the application.
"""
