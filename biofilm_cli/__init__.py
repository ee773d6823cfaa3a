"""The `biofilm` command line: argument parsing only; the numerics live in the packages."""
