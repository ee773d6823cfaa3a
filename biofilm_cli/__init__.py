"""The `biofilm` command line: argument parsing only; the numerics live in the packages.

:mod:`.main` (parser, dispatch, version), :mod:`.options` (``--preset``/``--set``, errors),
one module per group of sub-commands: :mod:`.params` (``params``, ``derive``),
:mod:`.stability` (``dispersion``, ``eigs``, ``verify``), :mod:`.run` (``run``),
:mod:`.compare` (``compare``, ``figures``).  No package of the project imports this one.
"""
