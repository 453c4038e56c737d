"""
The compiler of the core's kernels (numba), loaded without its YAML reader.

numba's configuration module imports yaml, when it is installed, to read an optional
``.numba_config.yaml`` in the working directory.  The planning core loads no YAML (the files/
adapter alone does: test/test_layering.py), so yaml is hidden while numba loads: numba then
reads its NUMBA_* environment variables as always, and no ``.numba_config.yaml``.

The kernels are cached on disk (``cache=True``, in ``__pycache__``), and numba checks a cached
kernel against its own source file only: a kernel of manifold/ that calls one of
model/kernels.py keeps the old callee after an edit of model/kernels.py alone.  After editing
a kernel, remove the cache: ``find cable_hexapod_planner -name '*.nb[ic]' -delete``.
"""

import sys

_yaml = sys.modules.get('yaml')
sys.modules['yaml'] = None  # 'import yaml' raises ImportError while numba loads
try:
    import numba
finally:
    if _yaml is None:
        del sys.modules['yaml']
    else:
        sys.modules['yaml'] = _yaml

#: numba.njit, for the kernels of model/, manifold/ and atlas/
njit = numba.njit
#: the options of the model's kernels (cached on disk, no Python exceptions for 1 / 0)
JIT = {'cache': True, 'nogil': True, 'fastmath': False, 'error_model': 'numpy'}
