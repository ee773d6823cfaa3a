"""Side-by-side benchmarks against peer codes (benchmarks/README.md).

The peers are never project dependencies: each benchmark runs the peer's side as a script
under a separate interpreter given on the command line (e.g. ``--dedalus-python PATH``, a venv
made as in benchmarks/README.md) and reads its JSON back; without it, the peer's side is
skipped with a message.
"""
