"""Tricept-class hybrid robots: symbolic kinematics and dynamics exported as C."""

__version__ = "0.1.0"
