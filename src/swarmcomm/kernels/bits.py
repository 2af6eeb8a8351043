"""Bit operations for compiled kernels: population count and trailing zeros of a uint64.

LLVM intrinsics, one instruction each where the CPU has it (POPCNT, TZCNT).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["popcount", "ctz"]


@intrinsic
def popcount(typingctx, x):
    """Population count of a uint64 (LLVM ctpop: one POPCNT instruction where the CPU has it)."""
    if not isinstance(x, types.Integer):
        return None
    sig = types.int64(x)

    def codegen(context, builder, signature, args):
        count = builder.ctpop(args[0])
        return builder.zext(count, ir.IntType(64)) if count.type.width < 64 else count

    return sig, codegen


@intrinsic
def ctz(typingctx, x):
    """Count of trailing zero bits of a non-zero uint64 (LLVM cttz: one TZCNT/BSF)."""
    if not isinstance(x, types.Integer):
        return None
    sig = types.int64(x)

    def codegen(context, builder, signature, args):
        count = builder.cttz(args[0], ir.Constant(ir.IntType(1), 1))
        return builder.zext(count, ir.IntType(64)) if count.type.width < 64 else count

    return sig, codegen
