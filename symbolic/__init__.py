"""Symbolic layer: free energy, kinematics, the three models, linearisation, parameters."""
