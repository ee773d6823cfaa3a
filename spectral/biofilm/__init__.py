"""The transient solver for the three biofilm models in the shear cell (docs/model.md s. 3-4)."""
