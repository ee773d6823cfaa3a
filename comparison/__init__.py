"""The paper's model comparison (section 7) and the publication figures.

* :mod:`comparison.runs`: models 1, 2, 3 of a preset in parallel processes;
* :mod:`comparison.data`: the run files read back, fields on fixed heights;
* :mod:`comparison.summary`: the quantitative comparison, from the netCDF files;
* :mod:`comparison.figures`: the six-panel, difference, history and ``vx`` figures;
* :mod:`comparison.compare`: one comparison (``biofilm compare``);
* :mod:`comparison.mesh`: the mesh study of fig6;
* :mod:`comparison.claims`: the numbers behind the paper's claims (``figures/claims.md``);
* :mod:`comparison.gallery`: ``biofilm figures`` (every published figure).

Figure style: :mod:`figure_style`; the ``compare`` and ``figures`` sub-commands:
:mod:`biofilm_cli.compare`.
"""
