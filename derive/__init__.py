"""Symbolic models of the Tricept class. Pure derivations: nothing here writes files."""
