"""Choosing and activating a Mitsuba 3 variant.

``llvm_ad_rgb`` (vectorised, JIT-compiled through LLVM) needs ``libLLVM`` 19:
Debian's ``libllvm19``. LLVM 14 is too old for Dr.Jit 1.5 and 15/16 abort at the
first render, so ``auto`` only takes the LLVM variant when a version-19 library
is found, and otherwise falls back to ``scalar_rgb`` with a warning.
"""

from __future__ import annotations

import glob
import logging
import os
import warnings

log = logging.getLogger(__name__)

VARIANTS = ("auto", "llvm_ad_rgb", "scalar_rgb")

_LIB_DIRS = (
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/usr/lib/llvm-19/lib",
    "/usr/lib",
    "/usr/local/lib",
    "/opt/homebrew/opt/llvm@19/lib",
    "/usr/local/opt/llvm@19/lib",
)
_LIB_PATTERNS = ("libLLVM-19*.so*", "libLLVM.so.19*", "libLLVM-19*.dylib", "libLLVM.19*.dylib")


def find_libllvm19() -> str | None:
    """Path of an LLVM 19 shared library, or None.

    ``DRJIT_LIBLLVM_PATH`` wins when it names an existing file.

    Example:
        >>> p = find_libllvm19()
        >>> p is None or "LLVM" in p
        True
    """
    env = os.environ.get("DRJIT_LIBLLVM_PATH")
    if env and os.path.isfile(env):
        return env
    for folder in _LIB_DIRS:
        for pattern in _LIB_PATTERNS:
            hits = sorted(glob.glob(os.path.join(folder, pattern)))
            if hits:
                return hits[0]
    return None


def resolve_variant(name: str = "auto") -> str:
    """Turn ``auto`` into a concrete variant name; check the others.

    Example:
        >>> resolve_variant("scalar_rgb")
        'scalar_rgb'
    """
    if name not in VARIANTS:
        raise ValueError(f"unknown Mitsuba variant {name!r} (choose from {', '.join(VARIANTS)})")
    if name != "auto":
        return name
    if find_libllvm19() is not None:
        return "llvm_ad_rgb"
    warnings.warn(
        "libLLVM 19 not found (apt-get install libllvm19): rendering with the slower scalar_rgb variant",
        RuntimeWarning,
        stacklevel=2,
    )
    return "scalar_rgb"


def activate_variant(name: str = "auto"):
    """Resolve ``name``, point Dr.Jit at LLVM 19 and make it Mitsuba's active variant.

    Returns:
        the ``mitsuba`` module, with the variant set.
    """
    variant = resolve_variant(name)
    if variant.startswith("llvm"):
        lib = find_libllvm19()
        if lib is None:
            from pets_usd.core.errors import PetsError

            raise PetsError(f"variant {variant}: libLLVM 19 not found (apt-get install libllvm19, or use scalar_rgb)")
        os.environ.setdefault("DRJIT_LIBLLVM_PATH", lib)
    import mitsuba as mi

    if mi.variant() != variant:
        mi.set_variant(variant)
        # Mitsuba logs to stdout; keep a library quiet unless something fails.
        mi.set_log_level(mi.LogLevel.Error)
    log.debug("mitsuba variant %s", variant)
    return mi
