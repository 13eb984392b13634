"""numba options from one place.

Every kernel module does ``from ._numba import njit_opts`` (or ``..``) and decorates with
``@numba.njit(**njit_opts)``; parallel kernels use ``njit_par``. ``cache=True`` keeps the
compiled machine code in ``__pycache__`` so only the first run after an install compiles.
"""

njit_opts = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
njit_par = {**njit_opts, "parallel": True}
#: reductions that may be reordered (vectorised sums of many terms; results to rounding)
njit_fast = {**njit_opts, "fastmath": True}
