"""The transient solver for the three biofilm models in the 1-D shear cell (MODEL.md s. 3-4)."""
