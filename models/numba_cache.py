"""Where numba keeps the compiled kernels (``@njit(cache=True)``): the user's cache folder, not the source tree.

By default numba writes its cache beside the source, in ``models/__pycache__/*.nbi`` and ``*.nbc``: into
an installed package's folder (or a checkout) that the project should not write into, and that may be
read-only. numba reads ``NUMBA_CACHE_DIR`` when it is imported (and when it reloads its configuration), and
picks a kernel's cache folder when the kernel is defined, so :func:`use_user_cache` runs when the
``models`` package is imported, before any kernel module: ``$XDG_CACHE_HOME/sas-rig/numba``, else
``~/.cache/sas-rig/numba``. A ``NUMBA_CACHE_DIR`` the user set is kept. Child processes (the recorder,
Dask workers) inherit the variable. This module imports nothing heavy: ``rig --help`` stays quick.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


def user_cache_dir(environ=None) -> Path:
    """``$XDG_CACHE_HOME/sas-rig/numba`` (an absolute XDG_CACHE_HOME only, as the XDG spec says), else
    ``~/.cache/sas-rig/numba``.

    >>> str(user_cache_dir({"XDG_CACHE_HOME": "/var/cache/me", "HOME": "/home/me"}))
    '/var/cache/me/sas-rig/numba'
    >>> str(user_cache_dir({"XDG_CACHE_HOME": "relative", "HOME": "/home/me"}))
    '/home/me/.cache/sas-rig/numba'
    """
    environ = os.environ if environ is None else environ
    xdg = environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path(environ.get("HOME") or Path.home()) / ".cache"
    return base / "sas-rig" / "numba"


def use_user_cache() -> None:
    """Point numba's cache at :func:`user_cache_dir` unless ``NUMBA_CACHE_DIR`` is set already; if numba
    was imported before (its configuration read without it), make it read the variable again."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    os.environ["NUMBA_CACHE_DIR"] = str(user_cache_dir())
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.reload_config()
