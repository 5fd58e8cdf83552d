"""SGM's inner loops written as LLVM vector code (numba ``@intrinsic`` functions).

:func:`path_update4` (and :func:`path_update2`) update the path vectors of one pixel for the
directions of one sweep,
``L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d-1) + P1, L_r(p-r, d+1) + P1, pm + P2) - pm``
(``pm = min_k L_r(p-r, k)``), in chunks of :data:`LANES` uint16 lanes, store their sum and
return their minima; :func:`sum_argmin` and :func:`lr_keys_min` are the winner-take-all and
the left-right check's per-pixel steps. They replace numba loops over the disparities that
LLVM vectorised on its own, at about half the cost per pixel: each such loop is entered behind
run-time overlap checks of every pair of arrays it touches (dozens per pixel when one loop
serves all directions), needs slice views whose reference counts are atomic operations, and
read the neighbours ``d - 1``, ``d + 1`` as loads shifted by one lane, which on the horizontal
path (whose previous vector was stored an instant before) cannot be forwarded from the store
buffer. Here each chunk is loaded once, aligned with how it was stored, and its neighbours
come from lane shuffles with the adjacent chunks.

Layout the callers guarantee (see :func:`~stereoslam.stereo._sgm_kernels.sgm_sweep4`): vectors
have ``nvec`` chunks (``Dp = LANES * nvec >= D``); a previous path vector is followed by one
more chunk of :data:`PAD_VALUE` (read as the ``d + 1`` neighbour of the last chunk, never
written); lanes ``>= D`` of new path vectors are set to PAD (never a minimum, and the padding
of the next step), those of the sums hold garbage. Arithmetic wraps in uint16 exactly as the
plain kernels' ``np.uint16`` casts do; the tests pin every caller to the plain kernels.

Arrays are read and written through their data pointers at flat element offsets, so each
intrinsic checks at compile time that they are C-contiguous with the expected dtype.

numba's on-disk cache keys a compiled function on its own source file only: after editing
this module, clear the cache of :mod:`._sgm_kernels` (or touch it).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: uint16 lanes per chunk: one 256-bit register (32 lanes, 512-bit registers on AVX-512,
#: measured no faster: the sweeps are bound by the horizontal path's latency, not by width)
LANES = 16
#: padding lanes (index -1 and >= D) of the path vectors: never a minimum, ``PAD + P1`` does
#: not wrap (``P1 <= 4000``)
PAD_VALUE = 0xFFFF - 4000

_I16 = ir.IntType(16)
_I32 = ir.IntType(32)
_I64 = ir.IntType(64)
_V16 = ir.VectorType(_I16, LANES)
_V8 = ir.VectorType(ir.IntType(8), LANES)


def _ptr(context, builder, aryty, ary, offset):
    """Pointer to element ``offset`` of the (C-contiguous) array's flat data."""
    return builder.gep(context.make_array(aryty)(context, builder, ary).data, [offset])


def _vload(builder, base, index, vty):
    p = builder.bitcast(builder.gep(base, [index]), vty.as_pointer())
    return builder.load(p, align=1)


def _vstore(builder, value, base, index):
    p = builder.bitcast(builder.gep(base, [index]), value.type.as_pointer())
    builder.store(value, p, align=1)


def _splat(builder, scalar):
    v = builder.insert_element(ir.Constant(_V16, ir.Undefined), scalar, ir.Constant(_I32, 0))
    zeros = ir.Constant(ir.VectorType(_I32, LANES), [0] * LANES)
    return builder.shuffle_vector(v, ir.Constant(_V16, ir.Undefined), zeros)


def _umin(builder, a, b):
    return builder.select(builder.icmp_unsigned("<", a, b), a, b)


def _as_i16(builder, v):
    return v if v.type == _I16 else builder.trunc(v, _I16)


def _as_i64(builder, v):
    return v if v.type == _I64 else builder.sext(v, _I64)


def _check_arrays(**arrays):
    """Typing-time check of the arrays an intrinsic reads or writes as raw memory: C-contiguous
    with the expected dtype (a mismatch would read or write wrong bytes, so it must not
    compile)."""
    for name, (ty, dtype) in arrays.items():
        if not (isinstance(ty, types.Array) and ty.dtype == dtype and ty.layout == "C"):
            raise TypeError(f"{name}: expected a C-contiguous {dtype} array; got {ty}")


def _reduce_umin(builder, vec):
    fn = cgutils.get_or_insert_function(
        builder.module, ir.FunctionType(_I16, [_V16]), f"llvm.vector.reduce.umin.v{LANES}i16")
    return builder.call(fn, [vec])


@intrinsic
def sum_argmin(typingctx, a, a_ofs, b, b_ofs, out, out_ofs, nvec, klo, khi):
    """Winner search over the sum of two uint16 cost vectors (one pixel of SGM's WTA).

    Stores ``s = a + b`` (``nvec`` chunks, uint16: the caller guarantees no overflow) at
    ``out[out_ofs:]`` and, over the candidates ``klo <= k <= khi``, finds the smallest sum
    ``cb``, its first index ``best`` and the smallest sum ``second`` over the candidates with
    ``|k - best| > 1`` (the uniqueness test's competitor; 0xFFFF when there is none).

    Returns
    -------
    int64
        ``best | cb << 16 | second << 32``.
    """
    _check_arrays(a=(a, types.uint16), b=(b, types.uint16), out=(out, types.uint16))
    sig = types.int64(a, a_ofs, b, b_ofs, out, out_ofs, nvec, klo, khi)

    def codegen(context, builder, sig, args):
        a_a, o_a, a_b, o_b, a_o, o_o, v_n, v_lo, v_hi = args
        at = sig.args
        ap = _ptr(context, builder, at[0], a_a, _as_i64(builder, o_a))
        bp = _ptr(context, builder, at[2], a_b, _as_i64(builder, o_b))
        op = _ptr(context, builder, at[4], a_o, _as_i64(builder, o_o))
        n = _as_i64(builder, v_n)
        lo = _splat(builder, _as_i16(builder, v_lo))
        hi = _splat(builder, _as_i16(builder, v_hi))
        ones = ir.Constant(_V16, [0xFFFF] * LANES)
        lane = ir.Constant(_V16, list(range(LANES)))

        def chunk_loop(body):
            acc = cgutils.alloca_once_value(builder, ones)
            with cgutils.for_range(builder, n) as loop:
                off = builder.mul(loop.index, ir.Constant(_I64, LANES))
                k = builder.add(lane, _splat(builder, builder.trunc(off, _I16)))
                ok = builder.and_(builder.icmp_unsigned(">=", k, lo),
                                  builder.icmp_unsigned("<=", k, hi))
                builder.store(_umin(builder, builder.load(acc), body(off, k, ok)), acc)
            return _reduce_umin(builder, builder.load(acc))

        # one pass: the sums, and per lane the smallest sum and its first chunk's k
        vmin = cgutils.alloca_once_value(builder, ones)
        vidx = cgutils.alloca_once_value(builder, ones)
        with cgutils.for_range(builder, n) as loop:
            off = builder.mul(loop.index, ir.Constant(_I64, LANES))
            k = builder.add(lane, _splat(builder, builder.trunc(off, _I16)))
            ok = builder.and_(builder.icmp_unsigned(">=", k, lo), builder.icmp_unsigned("<=", k, hi))
            s = builder.add(_vload(builder, ap, off, _V16), _vload(builder, bp, off, _V16))
            _vstore(builder, s, op, off)
            s = builder.select(ok, s, ones)
            m = builder.load(vmin)
            better = builder.icmp_unsigned("<", s, m)  # strict: a lane keeps its first minimum
            builder.store(builder.select(better, s, m), vmin)
            builder.store(builder.select(better, k, builder.load(vidx)), vidx)
        m = builder.load(vmin)
        cb = _reduce_umin(builder, m)
        at_min = builder.icmp_unsigned("==", m, _splat(builder, cb))
        best = _reduce_umin(builder, builder.select(at_min, builder.load(vidx), ones))
        # |k - best| <= 1  <=>  k + 1 - best in {0, 1, 2} (in wrapping uint16)
        shift = _splat(builder, builder.sub(ir.Constant(_I16, 1), best))
        two = ir.Constant(_V16, [2] * LANES)

        def competitors(off, k, ok):
            near = builder.icmp_unsigned("<=", builder.add(k, shift), two)
            far = builder.and_(ok, builder.not_(near))
            return builder.select(far, _vload(builder, op, off, _V16), ones)

        second = chunk_loop(competitors)
        out = builder.zext(best, _I64)
        out = builder.or_(out, builder.shl(builder.zext(cb, _I64), ir.Constant(_I64, 16)))
        return builder.or_(out, builder.shl(builder.zext(second, _I64), ir.Constant(_I64, 32)))

    return sig, codegen


@intrinsic
def lr_keys_min(typingctx, cost, c_ofs, rev, r_ofs, nvec, klo, khi):
    """One pixel's part of the left-right check's right-referenced WTA:
    ``rev[r_ofs + k] = min(rev[r_ofs + k], cost[c_ofs + k] << 8 | k)`` (int32 keys) for
    ``klo <= k <= khi``, ``k < LANES * nvec``; the other lanes are left as they are (they are
    read and rewritten unchanged, so ``rev`` needs ``LANES * nvec`` valid slots from
    ``r_ofs``). Exact for ``k < 256``."""
    _check_arrays(cost=(cost, types.uint16), rev=(rev, types.int32))
    sig = types.void(cost, c_ofs, rev, r_ofs, nvec, klo, khi)

    def codegen(context, builder, sig, args):
        a_c, o_c, a_r, o_r, v_n, v_lo, v_hi = args
        at = sig.args
        cp = _ptr(context, builder, at[0], a_c, _as_i64(builder, o_c))
        rp = _ptr(context, builder, at[2], a_r, _as_i64(builder, o_r))
        v32 = ir.VectorType(_I32, LANES)
        lane = ir.Constant(v32, list(range(LANES)))

        def splat32(x):
            v = builder.insert_element(ir.Constant(v32, ir.Undefined), x, ir.Constant(_I32, 0))
            return builder.shuffle_vector(v, ir.Constant(v32, ir.Undefined),
                                          ir.Constant(v32, [0] * LANES))

        lo = splat32(builder.trunc(_as_i64(builder, v_lo), _I32))
        hi = splat32(builder.trunc(_as_i64(builder, v_hi), _I32))
        eight = ir.Constant(v32, [8] * LANES)
        with cgutils.for_range(builder, _as_i64(builder, v_n)) as loop:
            off = builder.mul(loop.index, ir.Constant(_I64, LANES))
            k = builder.add(lane, splat32(builder.trunc(off, _I32)))
            key = builder.or_(builder.shl(builder.zext(_vload(builder, cp, off, _V16), v32), eight), k)
            old = _vload(builder, rp, off, v32)
            ok = builder.and_(builder.icmp_signed(">=", k, lo), builder.icmp_signed("<=", k, hi))
            better = builder.and_(ok, builder.icmp_signed("<", key, old))
            _vstore(builder, builder.select(better, key, old), rp, off)
        return context.get_dummy_value()

    return sig, codegen


def _paths_codegen(ndirs):
    """Code of :func:`path_update2` / :func:`path_update4` for ``ndirs`` directions."""

    def codegen(context, builder, sig, args):
        at = sig.args
        a_h, a_b, a_cost, a_tot = args[0:4]
        offs = [_as_i64(builder, v) for v in args[4 : 4 + 2 * ndirs]]
        o_cost, o_tot = (_as_i64(builder, v) for v in args[4 + 2 * ndirs : 6 + 2 * ndirs])
        rest = args[6 + 2 * ndirs :]
        pms = [_splat(builder, _as_i16(builder, v)) for v in rest[0:ndirs]]
        bases = [_splat(builder, _as_i16(builder, v)) for v in rest[ndirs : 2 * ndirs]]
        v_p1, v_nvec, v_dlast, v_stream = rest[2 * ndirs :]
        hp = _ptr(context, builder, at[0], a_h, ir.Constant(_I64, 0))
        bp = _ptr(context, builder, at[1], a_b, ir.Constant(_I64, 0))
        kp = _ptr(context, builder, at[2], a_cost, o_cost)
        tp = _ptr(context, builder, at[3], a_tot, o_tot)
        # direction 0 (horizontal) lives in a_h, the others in a_b
        prevs = [builder.gep(hp if i == 0 else bp, [offs[2 * i]]) for i in range(ndirs)]
        curs = [builder.gep(hp if i == 0 else bp, [offs[2 * i + 1]]) for i in range(ndirs)]
        p1v = _splat(builder, _as_i16(builder, v_p1))
        padv = ir.Constant(_V16, [PAD_VALUE] * LANES)
        lane = ir.Constant(_V16, list(range(LANES)))
        down = ir.Constant(ir.VectorType(_I32, LANES), [LANES - 1 + i for i in range(LANES)])
        up = ir.Constant(ir.VectorType(_I32, LANES), [1 + i for i in range(LANES)])
        n = _as_i64(builder, v_nvec)
        dlast16 = _as_i16(builder, v_dlast)
        zero = ir.Constant(_I64, 0)
        accs = [cgutils.alloca_once_value(builder, ir.Constant(_V16, [0xFFFF] * LANES))
                for _ in range(ndirs)]
        lefts = [cgutils.alloca_once_value(builder, padv) for _ in range(ndirs)]
        thises = [cgutils.alloca_once_value(builder, _vload(builder, p, zero, _V16))
                  for p in prevs]
        def chunk(off, keep):
            """One chunk of every direction; ``keep``: the real lanes (last chunk only)."""
            offn = builder.add(off, ir.Constant(_I64, LANES))
            c = builder.zext(_vload(builder, kp, off, _V8), _V16)
            total = None
            for i in range(ndirs):
                th = builder.load(thises[i])
                nx = _vload(builder, prevs[i], offn, _V16)
                a1 = builder.shuffle_vector(builder.load(lefts[i]), th, down)
                a2 = builder.shuffle_vector(th, nx, up)
                m = _umin(builder, th, bases[i])
                m = _umin(builder, m, builder.add(a1, p1v))
                m = _umin(builder, m, builder.add(a2, p1v))
                v = builder.add(c, builder.sub(m, pms[i]))
                if keep is not None:
                    v = builder.select(keep, v, padv)
                _vstore(builder, v, curs[i], off)
                total = v if total is None else builder.add(total, v)
                builder.store(_umin(builder, builder.load(accs[i]), v), accs[i])
                builder.store(th, lefts[i])
                builder.store(nx, thises[i])
            p = builder.bitcast(builder.gep(tp, [off]), _V16.as_pointer())
            with builder.if_else(stream) as (then, otherwise):
                with then:
                    st = builder.store(total, p, align=32)
                    st.set_metadata("nontemporal", nontemporal)
                with otherwise:
                    builder.store(total, p, align=1)

        stream = builder.icmp_unsigned("!=", v_stream, ir.Constant(v_stream.type, 0))
        nontemporal = builder.module.add_metadata([ir.Constant(_I32, 1)])
        # all chunks but the last need no lane mask: the loop body stays as short as it can
        with cgutils.for_range(builder, builder.sub(n, ir.Constant(_I64, 1))) as loop:
            chunk(builder.mul(loop.index, ir.Constant(_I64, LANES)), None)
        last = builder.mul(builder.sub(n, ir.Constant(_I64, 1)), ir.Constant(_I64, LANES))
        chunk(last, builder.icmp_unsigned("<", lane, _splat(builder, dlast16)))
        out = ir.Constant(_I64, 0)
        for i in range(ndirs):
            mn = builder.zext(_reduce_umin(builder, builder.load(accs[i])), _I64)
            out = builder.or_(out, builder.shl(mn, ir.Constant(_I64, 16 * i)))
        return out

    return codegen


def _paths_signature(ndirs, args):
    """Check the arrays of :func:`path_update2` / :func:`path_update4`; their signature."""
    h, b, cost, total = args[0:4]
    _check_arrays(hbuf=(h, types.uint16), bufs=(b, types.uint16), cost=(cost, types.uint8),
                  total=(total, types.uint16))
    return types.int64(*args)


@intrinsic
def path_update2(typingctx, hbuf, bufs, cost, total, h_prev, h_cur, v_prev, v_cur, cost_ofs,
                 total_ofs, pm_h, pm_v, base_h, base_v, p1, nvec, dlast, stream):
    """The horizontal and the vertical path update of one pixel in one pass over the chunks
    (see :func:`path_update4`)."""
    sig = _paths_signature(2, (hbuf, bufs, cost, total, h_prev, h_cur, v_prev, v_cur, cost_ofs,
                               total_ofs, pm_h, pm_v, base_h, base_v, p1, nvec, dlast, stream))
    return sig, _paths_codegen(2)


@intrinsic
def path_update4(typingctx, hbuf, bufs, cost, total, h_prev, h_cur, v_prev, v_cur, a_prev,
                 a_cur, b_prev, b_cur, cost_ofs, total_ofs, pm_h, pm_v, pm_a, pm_b, base_h,
                 base_v, base_a, base_b, p1, nvec, dlast, stream):
    """The four path updates of one pixel in one sweep (horizontal, vertical and the two
    diagonals) in one pass over the chunks.

    Parameters (offsets are flat element offsets)
    ----------
    hbuf, bufs : uint16 arrays
        Path vectors: the horizontal ones in ``hbuf``, the others in ``bufs``; direction
        ``r``'s previous vector at ``*_prev`` (``nvec`` chunks + one PAD chunk), its new one
        written at ``*_cur``.
    cost, cost_ofs : uint8 array, int
        The pixel's costs ``C(p, 0 .. Dp-1)``, loaded once for all directions.
    total, total_ofs : uint16 array, int
        Receives the sum of the new vectors (stored once: no read-modify-write per
        direction).
    pm_*, base_* : uint16
        Each direction's ``min_k L_r(p-r, k)`` and ``pm + P2`` (P2 adapted per step).
    p1 : uint16
    nvec : int
        Chunks per vector (>= 1).
    dlast : int
        Real lanes of the last chunk, ``D - LANES * (nvec - 1)`` (1..LANES).

    Returns
    -------
    int64
        The four minima, 16 bits each: horizontal in bits 0-15, vertical 16-31, then the
        diagonals.
    """
    sig = _paths_signature(4, (hbuf, bufs, cost, total, h_prev, h_cur, v_prev, v_cur, a_prev,
                               a_cur, b_prev, b_cur, cost_ofs, total_ofs, pm_h, pm_v, pm_a,
                               pm_b, base_h, base_v, base_a, base_b, p1, nvec, dlast, stream))
    return sig, _paths_codegen(4)


@intrinsic
def hamming_costs(typingctx, code, rcodes, r_ofs, out, out_ofs, nvec, k0, k1, invalid):
    """Census costs of one pixel: ``out[out_ofs + k] = popcount(code ^ rcodes[r_ofs + k])``
    for ``k0 <= k < k1`` and ``invalid`` for the other ``k < LANES * nvec`` (``rcodes``: a
    reversed census row, so that the right pixels of increasing ``k`` are consecutive)."""
    _check_arrays(rcodes=(rcodes, types.uint64), out=(out, types.uint8))
    sig = types.void(code, rcodes, r_ofs, out, out_ofs, nvec, k0, k1, invalid)

    def codegen(context, builder, sig, args):
        v_code, a_r, o_r, a_o, o_o, v_n, v_k0, v_k1, v_inv = args
        at = sig.args
        rp = _ptr(context, builder, at[1], a_r, _as_i64(builder, o_r))
        op = _ptr(context, builder, at[3], a_o, _as_i64(builder, o_o))
        v64 = ir.VectorType(_I64, LANES)
        idx0 = ir.Constant(ir.VectorType(_I32, LANES), [0] * LANES)
        code = builder.insert_element(ir.Constant(v64, ir.Undefined),
                                      context.cast(builder, v_code, at[0], types.uint64),
                                      ir.Constant(_I32, 0))
        code = builder.shuffle_vector(code, ir.Constant(v64, ir.Undefined), idx0)
        lo = _splat(builder, _as_i16(builder, v_k0))
        hi = _splat(builder, _as_i16(builder, v_k1))
        inv = builder.insert_element(ir.Constant(_V8, ir.Undefined),
                                     context.cast(builder, v_inv, at[8], types.uint8),
                                     ir.Constant(_I32, 0))
        inv = builder.shuffle_vector(inv, ir.Constant(_V8, ir.Undefined), idx0)
        lane = ir.Constant(_V16, list(range(LANES)))
        ctpop = cgutils.get_or_insert_function(builder.module, ir.FunctionType(v64, [v64]),
                                               f"llvm.ctpop.v{LANES}i64")
        with cgutils.for_range(builder, _as_i64(builder, v_n)) as loop:
            off = builder.mul(loop.index, ir.Constant(_I64, LANES))
            bits = builder.call(ctpop, [builder.xor(_vload(builder, rp, off, v64), code)])
            k = builder.add(lane, _splat(builder, builder.trunc(off, _I16)))
            ok = builder.and_(builder.icmp_unsigned(">=", k, lo), builder.icmp_unsigned("<", k, hi))
            _vstore(builder, builder.select(ok, builder.trunc(bits, _V8), inv), op, off)
        return context.get_dummy_value()

    return sig, codegen
