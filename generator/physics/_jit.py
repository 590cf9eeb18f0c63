"""``njit`` with on-disk caching that degrades gracefully.

``numba.njit(cache=True)`` raises at decoration time when neither the package's ``__pycache__`` nor the
user-wide cache folder (or ``NUMBA_CACHE_DIR``) is writable.  Then we compile without the cache: slower
start-up, same results.
"""

from __future__ import annotations

import warnings

import numba


def njit(fn=None, *, cache: bool = False, **kwargs):
    def wrap(f):
        if cache:
            try:
                return numba.njit(cache=True, **kwargs)(f)
            except RuntimeError as exc:  # "cannot cache function ...: no locator available"
                warnings.warn(f"numba cache unavailable ({exc}); compiling without it", stacklevel=3)
        return numba.njit(**kwargs)(f)

    return wrap(fn) if fn is not None else wrap
