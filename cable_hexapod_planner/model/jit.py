"""
The compiler of the core's kernels (numba), loaded without its YAML reader.

numba's configuration module imports yaml, when it is installed, to read an optional
``.numba_config.yaml`` in the working directory.  The planning core loads no YAML (the files/
adapter alone does: test/test_layering.py), so yaml is hidden while numba loads: numba then
reads its NUMBA_* environment variables as always, and no ``.numba_config.yaml``.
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
