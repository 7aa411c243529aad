"""Array views without reference counting, for the kernels' hot loops.

numba counts references on every array a function body binds or passes on (``NRT_incref`` /
``NRT_decref``: an atomic add each), also inside ``inline="always"`` helpers: in the closed loop
that was ~20 atomics a station tick (most of the tick's time, measured with the tick alone:
docs/performance.md) and two a plant step. ``view(a)`` is ``numba.carray`` over ``a``'s memory: the same data, shape
and dtype, but no meminfo, so the compiled code has nothing to count. The owner must outlive the
view: a kernel takes the owners as its arguments (the caller holds them for the call) and makes
the views on entry (lanes.lanes_kernel and lanes_body).
"""

from __future__ import annotations

from numba import carray, njit, types
from numba.extending import intrinsic


@intrinsic
def _data(typingctx, arr):
    """The array's data pointer, typed as its dtype."""
    if not isinstance(arr, types.Array) or arr.layout != "C":
        return None

    def codegen(context, builder, sig, args):
        return context.make_array(sig.args[0])(context, builder, args[0]).data

    return types.CPointer(arr.dtype)(arr), codegen


@njit(cache=True, inline="always")
def view(a):
    """``a`` (C-contiguous) as an unreferenced carray."""
    return carray(_data(a), a.shape)
