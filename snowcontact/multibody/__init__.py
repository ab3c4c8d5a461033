"""Everything of snowcontact that imports MuJoCo.

- ``mjcf``: MJCF generation of the quarter- and half-car (``snowcontact generate-models``);
- ``simulation``: the glue: snow-contact callback, run loop, rollout, results;
- ``native_law``: the same contact law in native code (a numba cfunc without the GIL).
"""
