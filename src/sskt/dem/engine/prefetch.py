"""Software prefetch from compiled kernels: ``llvm.prefetch`` on an array element.

A prefetch asks the memory system to bring the cache line of an element in ahead of its use; it
changes no value and cannot fault (an address out of the array is simply not fetched), so a kernel
gives the same result bit for bit with or without it. The pair loop uses it where its accesses are
scattered and the arrays do not fit in the caches (:data:`sskt.dem.engine.simulate.PREFETCH_FROM`).

Numba has no prefetch of its own; these are Numba intrinsics that emit the LLVM intrinsic
(``prefetchw`` / ``prefetcht0`` on x86-64).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_I32 = ir.IntType(32)


def _codegen(write: bool):
    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        idx = [context.cast(builder, a, t, types.intp) for a, t in zip(args[1:], signature.args[1:])]
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, idx, wraparound=False)
        fnty = ir.FunctionType(ir.VoidType(), [cgutils.voidptr_t, _I32, _I32, _I32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch." + cgutils.voidptr_t.intrinsic_name)
        # (address, 1 = for writing / 0 = for reading, locality 3 = keep in all cache levels, 1 = data)
        builder.call(fn, [builder.bitcast(ptr, cgutils.voidptr_t), _I32(int(write)), _I32(3), _I32(1)])
        return context.get_dummy_value()

    return codegen


def _check(arr, idx):
    if not isinstance(arr, types.Array) or arr.ndim != len(idx) or not all(isinstance(t, types.Integer) for t in idx):
        raise TypeError("prefetch: an array and one integer index per dimension")


@intrinsic
def prefetch_read(typingctx, arr, i, j):
    """Prefetch the line of ``arr[i, j]`` (2-d) for reading."""
    _check(arr, (i, j))
    return types.void(arr, i, j), _codegen(False)


@intrinsic
def prefetch_write(typingctx, arr, i, j):
    """Prefetch the line of ``arr[i, j]`` (2-d) for writing (the line is fetched for ownership)."""
    _check(arr, (i, j))
    return types.void(arr, i, j), _codegen(True)


@intrinsic
def prefetch_write1(typingctx, arr, i):
    """Prefetch the line of ``arr[i]`` (1-d) for writing."""
    _check(arr, (i,))
    return types.void(arr, i), _codegen(True)
