"""The paper's figures (Mo, Wang et al. 2023) redrawn from a paper-grid archive, each with its claims.

A paper-grid archive is a ``grid`` study over ``Ra`` and ``meshing_count`` (or the study named ``paper``,
``studies/paper.toml``) that kept the series (deflection, spectra, wear profiles, VMD modes, TVMS). Figures 1,
5 and 10 are computed by the physics layer at report time (they are not study outputs); the others come from
the archive. Every figure carries the paper's claims, our number next to each, and a verdict; where we do not
reproduce a claim the note says why (``docs`` and the physics spec, ``physics.md``, give the background). Any
subset of the paper's grid works: figures whose samples are missing are skipped, and a claim whose sample is
missing says so.

* :mod:`.claims`: the claims as pure functions of numbers, with named and sourced thresholds (no matplotlib);
* :mod:`.grid`: the archive by (Ra, N); :mod:`.figure`: a reproduced figure with its claims;
* :mod:`.surface` (Figs 1, 5, 10), :mod:`.wear` (7, 8, 15), :mod:`.stiffness` (12, 13), :mod:`.dynamics`
  (16 to 21): the drawing, one module per stage of the model;
* :mod:`.registry`: :func:`paper_figures`, every figure in the paper's order.

Importing this package loads no matplotlib; the drawing modules do.
"""
