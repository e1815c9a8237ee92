"""Row bit masks of class maps, for the compiled scans.

A mask array is ``(rows, words)`` uint64: bit ``b`` of word ``j`` of row ``r`` stands for column
``64 j + b`` (bits past the last column are 0). Whole rows of samples are then tested a word at a
time: the robot detector removes field lines and finds the field horizon on them
(:mod:`cmdash_team.vision.robots`), and the line-point scan visits only the white samples next to
green ones (:mod:`cmdash_team.vision.objects`).

A word's masks are made by :func:`_word_masks`, a few lines of LLVM IR: the word's samples loaded
as one 64-byte vector (a masked load, which reads no byte past the row's end), compared with a
class code byte by byte and the 64 results taken as the word's bits (on AVX-512 CPUs one compare
instruction each), instead of a compare, shift and or per sample.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils, errors
from numba.cpython.unsafe.numbers import trailing_zeros
from numba.extending import intrinsic

#: Bits in one mask word.
WORD_BITS = 64
#: Class codes of the masks :func:`class_masks` writes (``Colour.WHITE``, ``Colour.GREEN``).
_WHITE, _GREEN = 2, 1


@intrinsic
def _word_masks(typingctx, img, out, r, start, count):  # pragma: no cover - compiled
    """``(white, green)``: bit ``b`` set where sample ``start + b`` of row ``r`` of ``img`` is
    white (2), or green (1), for ``b < count`` (``1 <= count <= 64``); the samples are copied to
    ``out``'s row too. ``img`` and ``out`` are C-contiguous 2-D uint8 arrays of one shape, and the
    samples must lie in the row. Only those samples are read and written (masked vector load and
    store)."""
    for arg, name in ((img, "img"), (out, "out")):
        if not (isinstance(arg, types.Array) and arg.ndim == 2 and arg.dtype == types.uint8 and arg.layout == "C"):
            raise errors.TypingError(f"_word_masks: {name} must be a C-contiguous 2-D uint8 array, got {arg}")
    sig = types.UniTuple(types.uint64, 2)(img, out, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        src_ty, dst_ty = signature.args[:2]
        src_val, dst_val, row, first, n = args
        src = context.make_array(src_ty)(context, builder, src_val)
        dst = context.make_array(dst_ty)(context, builder, dst_val)
        byte, word, flag = ir.IntType(8), ir.IntType(64), ir.IntType(1)
        vector, lanes, align = ir.VectorType(byte, WORD_BITS), ir.VectorType(flag, WORD_BITS), ir.IntType(32)
        cols = cgutils.unpack_tuple(builder, src.shape, 2)[1]
        offset = builder.add(builder.mul(row, cols), first)
        pointer = vector.as_pointer()
        src_ptr = builder.bitcast(builder.gep(src.data, [offset]), pointer)
        dst_ptr = builder.bitcast(builder.gep(dst.data, [offset]), pointer)
        one = ir.Constant(word, 1)
        used = builder.select(builder.icmp_unsigned(">=", n, ir.Constant(word, WORD_BITS)), ir.Constant(word, -1),
                              builder.sub(builder.shl(one, n), one))  # the low ``count`` bits
        lane_mask = builder.bitcast(used, lanes)
        load = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vector, [pointer, align, lanes, vector]),
                                              "llvm.masked.load.v64i8.p0")
        store = cgutils.get_or_insert_function(builder.module,
                                               ir.FunctionType(ir.VoidType(), [vector, pointer, align, lanes]),
                                               "llvm.masked.store.v64i8.p0")
        samples = builder.call(load, [src_ptr, ir.Constant(align, 1), lane_mask, ir.Constant(vector, None)])
        builder.call(store, [samples, dst_ptr, ir.Constant(align, 1), lane_mask])
        codes = (_WHITE, _GREEN)
        equal = [builder.icmp_unsigned("==", samples, ir.Constant(vector, [code] * WORD_BITS)) for code in codes]
        masks = [builder.and_(builder.bitcast(lanes_equal, word), used) for lanes_equal in equal]
        return context.make_tuple(builder, signature.return_type, masks)

    return sig, codegen


@njit(cache=True)
def class_masks(img, out, white, green):  # pragma: no cover - compiled
    """Copy ``img`` to ``out`` (C-contiguous, of ``img``'s shape) and write, per row, bit masks of
    its white (2) and green (1) samples into ``white`` and ``green``, a word at a time
    (:func:`_word_masks`)."""
    src = np.ascontiguousarray(img)
    rows, cols = src.shape
    if out.shape != src.shape:
        raise ValueError("class_masks: out must have the image's shape")
    for r in range(rows):
        for j in range(white.shape[1]):
            base = WORD_BITS * j
            white[r, j], green[r, j] = _word_masks(src, out, r, base, min(WORD_BITS, cols - base))


@njit(cache=True)
def left_set(masks, r, j):  # pragma: no cover - compiled
    """Word ``j`` of row ``r`` with bit ``b`` set where column ``64 j + b - 1`` is set (each
    column's left neighbour). The words are read here and the shift is scalar (:func:`_from_left`):
    a helper taking the array with a branch in it keeps numba's reference counting of the array
    (two atomic calls) in every caller's row loop."""
    return _from_left(masks[r, j], masks[r, max(j - 1, 0)], j > 0)


@njit(cache=True)
def right_set(masks, r, j):  # pragma: no cover - compiled
    """Word ``j`` of row ``r`` with bit ``b`` set where column ``64 j + b + 1`` is set (each
    column's right neighbour); as :func:`left_set`."""
    words = masks.shape[1]
    return _from_right(masks[r, j], masks[r, min(j + 1, words - 1)], j + 1 < words)


@njit(cache=True)
def _from_left(word, lower, carry):  # pragma: no cover - compiled
    """``word`` shifted up a bit, with the top bit of the word below (``lower``) carried in when
    ``carry``."""
    m = word << np.uint64(1)
    if carry:
        m |= lower >> np.uint64(WORD_BITS - 1)
    return m


@njit(cache=True)
def _from_right(word, upper, carry):  # pragma: no cover - compiled
    """``word`` shifted down a bit, with the bottom bit of the word above (``upper``) carried in
    when ``carry``."""
    m = word >> np.uint64(1)
    if carry:
        m |= upper << np.uint64(WORD_BITS - 1)
    return m


@njit(cache=True)
def lowest_bit(m):  # pragma: no cover - compiled
    """Index of the lowest set bit of a non-zero word (take it off with ``m & (m - 1)``)."""
    return np.int64(trailing_zeros(m))
