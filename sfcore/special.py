"""scipy's scalar normal CDF and base-2 exponential, callable from compiled kernels.

`sfcore.passing` integrates offset discs with scipy's ``ndtr`` and ``exp2`` (scalar C, the same
bits on every CPU, where numpy's own ``exp`` is SVML's on AVX-512). Its compiled quadrature must
call the very same functions to give the same plans: these are scipy's own, the C entry points
that ``scipy.special.cython_special`` exports, which its ufuncs' loops call too
(``tests/test_special.py`` holds them to the ufuncs bit for bit). Each is registered with LLVM
under a name of its own when this module is imported, so that a kernel that calls it is cached
like any other (it names the symbol; a ctypes pointer would be a constant of one process).
"""

from __future__ import annotations

import llvmlite.binding as llvm
from numba import types
from numba.extending import get_cython_function_address

#: ``cpdef double f(double)`` in Cython's C signature: ``double (double x, int skip_dispatch)``.
_SIGNATURE = types.float64(types.float64, types.intc)


def _scipy_function(symbol: str, cython_name: str) -> types.ExternalFunction:
    try:
        address = get_cython_function_address("scipy.special.cython_special", cython_name)
    except ValueError:  # another scipy, its fused functions numbered otherwise
        import scipy

        raise ImportError(f"sfcore needs scipy.special.cython_special's {cython_name} (scipy 1.17, as "
                          f"constraints.txt pins); this scipy {scipy.__version__} has none") from None
    llvm.add_symbol(symbol, address)
    return types.ExternalFunction(symbol, _SIGNATURE)


#: ``ndtr(x, 1)``: the standard normal CDF, `scipy.special.ndtr` (its real overload).
ndtr = _scipy_function("sfcore_scipy_ndtr", "__pyx_fuse_1ndtr")
#: ``exp2(x, 1)``: ``2**x``, `scipy.special.exp2`.
exp2 = _scipy_function("sfcore_scipy_exp2", "exp2")
