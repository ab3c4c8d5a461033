"""Everything of snowcontact that imports MuJoCo.

- ``mjcf``: building the MJCF of the quarter-car, half-car and full car, and their scenes;
- ``calibration``: what is solved on the compiled model: the tyre solref, the ``home`` keyframe;
- ``publish``: the ``models/`` folders (``snowcontact generate-models``): files, READMEs, LICENSE;
- ``simulation``: the glue: snow-contact callback, run loop, rollout, results;
- ``native_law``: the same contact law in native code (a numba cfunc without the GIL).
"""
