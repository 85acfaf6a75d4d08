"""A cache hint for compiled kernels: fetch an array's row before it is read (numba intrinsic).

A copy's receiver in a big fleet is a random robot, its rows far from the last one's;
``robot.mobile`` asks for the next receiver's rows while the current one updates. The hint
reads and writes nothing, so no number can change. Imported only when the kernels are
compiled (``asyncmsn.jit``): interpreted kernels use a no-op.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["prefetch"]


def _prefetch_name() -> str:
    # LLVM's name for the intrinsic on this llvmlite's pointers (typed "i8*" or opaque "ptr").
    return "llvm.prefetch.p0i8" if str(ir.IntType(8).as_pointer()) == "i8*" else "llvm.prefetch.p0"


PREFETCH = _prefetch_name()


@intrinsic
def prefetch(typingctx, arr, i, r):  # pragma: no cover - runs while numba compiles
    """Ask the CPU to fetch the cache line of ``arr[i, r, 0..]`` (``r`` ignored if 1-D).

    A hint: nothing is read or written, so no number can change.
    """

    def codegen(context, builder, sig, args):
        aryty = sig.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        inds = [args[1], args[2], *[zero] * (aryty.ndim - 2)][: aryty.ndim]
        ptr = cgutils.get_item_pointer2(
            context, builder, data=ary.data, shape=cgutils.unpack_tuple(builder, ary.shape),
            strides=cgutils.unpack_tuple(builder, ary.strides), layout=aryty.layout, inds=inds,
        )  # fmt: skip
        byte_ptr, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [byte_ptr, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, PREFETCH)
        # Read, keep in all cache levels, data cache.
        flags = [ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)]
        builder.call(fn, [builder.bitcast(ptr, byte_ptr), *flags])
        return context.get_dummy_value()

    return types.none(arr, types.intp, types.intp), codegen
