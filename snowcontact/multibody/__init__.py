"""Everything of snowcontact that imports MuJoCo (``models.MODELS`` reaches it only when a run asks).

- ``mjcf``: building the MJCF of the quarter-car, half-car and full car, and their scenes;
- ``calibration``: what is solved on the compiled model: the tyre solref, the ``home`` keyframe;
- ``publish``: the ``models/`` folders (``snowcontact generate-models``): files, READMEs, LICENSE;
- ``scenes``: the compiled scenes of runs, kept per process;
- ``track``: what a wheel track's tyres ask of the terrain, in a window that moves on (pure numpy);
- ``contact``: the snow contact of one wheel track: its ruts and the forces on its wheels, and MuJoCo's
  passive callback of it (the Python reference);
- ``prepare``, ``stepping``, ``results``: a run's set-up and static start, its step loops, the ``Result`` of
  each block of rows;
- ``plugin``: the same contact as a MuJoCo engine plugin in C (``snowcontact/plugin/wong.c``): loading it, binding
  its instances to a run.
"""
