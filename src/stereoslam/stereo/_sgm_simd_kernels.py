"""SGM's inner loops written as LLVM vector code (numba ``@intrinsic`` functions).

:func:`path_update4` (and :func:`path_update2`) update the path vectors of one pixel for the
directions of one sweep,
``L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d-1) + P1, L_r(p-r, d+1) + P1, pm + P2) - pm``
(``pm = min_k L_r(p-r, k)``), in chunks of :data:`LANES` uint16 lanes, store their sum and
return their minima; :func:`sum_argmin` and :func:`lr_window_step` are the winner-take-all
and the left-right check's per-pixel steps. They replace numba loops over the disparities that
LLVM vectorised on its own, at about half the cost per pixel: each such loop is entered behind
run-time overlap checks of every pair of arrays it touches (dozens per pixel when one loop
serves all directions), needs slice views whose reference counts are atomic operations, and
read the neighbours ``d - 1``, ``d + 1`` as loads shifted by one lane, which on the horizontal
path (whose previous vector was stored an instant before) cannot be forwarded from the store
buffer. Here the horizontal path's chunks are loaded once, aligned with how they were stored,
and their neighbours come from lane shuffles with the adjacent chunks; the other directions'
previous vectors were stored a row earlier, so their neighbours are loads shifted by one lane
(two loads instead of four shuffles and two carried registers per chunk: on AVX2, with 16
vector registers, the carried ones were spilled; a sweep went from 16.3 to 14.7 ms on
Motorcycle, one thread). ``min(a + P1, b + P1)`` is computed as ``min(a, b) + P1``.

Layout the callers guarantee (see :func:`~stereoslam.stereo._sgm_kernels.sgm_sweep4`): vectors
have ``nvec`` chunks (``Dp = LANES * nvec >= D``); a previous path vector is followed by one
more chunk of :data:`PAD_VALUE` (read as the ``d + 1`` neighbour of the last chunk, never
written), and in ``bufs`` (the directions that come from the previous row) preceded by a PAD
lane (the ``d - 1`` neighbour of lane 0, read by a load shifted by one lane); lanes ``>= D``
of new path vectors are set to PAD (never a minimum, and the padding of the next step), those
of the sums hold garbage. Arithmetic wraps in uint16 exactly as the plain kernels'
``np.uint16`` casts do; the tests pin every caller to the plain kernels.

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


def _sum_argmin_codegen():
    """Code of :func:`sum_argmin`."""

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

        nm1 = builder.sub(n, ir.Constant(_I64, 1))
        top = builder.mul(nm1, ir.Constant(_I64, LANES))
        zero = ir.Constant(_I64, 0)
        # every candidate but those of the last chunk (the common case): no range masks
        full = builder.and_(builder.icmp_signed("==", _as_i64(builder, v_lo), zero),
                            builder.icmp_signed(">=", _as_i64(builder, v_hi), top))

        def chunk_k(off):
            return builder.add(lane, _splat(builder, builder.trunc(off, _I16)))

        def in_range(k):
            return builder.and_(builder.icmp_unsigned(">=", k, lo), builder.icmp_unsigned("<=", k, hi))

        def chunk_loops(body, acc):
            """``body(off, k, masked, acc)`` for every chunk (``masked``: whether the lanes
            must be tested against the ranges; not where all are candidates)."""
            def run(count, masked):
                with cgutils.for_range(builder, count) as loop:
                    off = builder.mul(loop.index, ir.Constant(_I64, LANES))
                    body(off, chunk_k(off), masked, acc)

            with builder.if_else(full) as (then, otherwise):
                with then:
                    run(nm1, False)
                    body(top, chunk_k(top), True, acc)
                with otherwise:
                    run(n, True)

        # one pass: the sums, and per lane the smallest sum and its first chunk's k
        vmin = cgutils.alloca_once_value(builder, ones)
        vidx = cgutils.alloca_once_value(builder, ones)

        def sums(off, k, masked, acc):
            s = builder.add(_vload(builder, ap, off, _V16), _vload(builder, bp, off, _V16))
            _vstore(builder, s, op, off)
            if masked:
                s = builder.select(in_range(k), s, ones)
            m = builder.load(vmin)
            better = builder.icmp_unsigned("<", s, m)  # strict: a lane keeps its first minimum
            builder.store(builder.select(better, s, m), vmin)
            builder.store(builder.select(better, k, builder.load(vidx)), vidx)

        chunk_loops(sums, vmin)
        m = builder.load(vmin)
        cb = _reduce_umin(builder, m)
        at_min = builder.icmp_unsigned("==", m, _splat(builder, cb))
        best = _reduce_umin(builder, builder.select(at_min, builder.load(vidx), ones))
        # |k - best| <= 1  <=>  k + 1 - best in {0, 1, 2} (in wrapping uint16)
        shift = _splat(builder, builder.sub(ir.Constant(_I16, 1), best))
        two = ir.Constant(_V16, [2] * LANES)
        vsec = cgutils.alloca_once_value(builder, ones)

        def competitors(off, k, masked, acc):
            far = builder.icmp_unsigned(">", builder.add(k, shift), two)
            if masked:
                far = builder.and_(in_range(k), far)
            v = builder.select(far, _vload(builder, op, off, _V16), ones)
            builder.store(_umin(builder, builder.load(acc), v), acc)

        chunk_loops(competitors, vsec)
        second = _reduce_umin(builder, builder.load(vsec))
        out = builder.zext(best, _I64)
        out = builder.or_(out, builder.shl(builder.zext(cb, _I64), ir.Constant(_I64, 16)))
        return builder.or_(out, builder.shl(builder.zext(second, _I64), ir.Constant(_I64, 32)))

    return codegen


@intrinsic
def sum_argmin(typingctx, a, a_ofs, b, b_ofs, out, out_ofs, nvec, klo, khi):
    """Winner search over the sum of two uint16 cost vectors (one pixel of SGM's WTA).

    Stores ``s = a + b`` (``nvec`` chunks, uint16: the caller guarantees no overflow) at
    ``out[out_ofs:]`` and, over the candidates ``klo <= k <= khi``, finds the smallest sum
    ``cb``, its first index ``best`` and the smallest sum ``second`` over the candidates with
    ``|k - best| > 1`` (the uniqueness test's competitor; 0xFFFF when there is none). Where
    ``klo = 0`` and all chunks but the last are candidates (every pixel away from the
    borders), the range masks are left out of all but the last chunk.

    Returns
    -------
    int64
        ``best | cb << 16 | second << 32``.
    """
    _check_arrays(a=(a, types.uint16), b=(b, types.uint16), out=(out, types.uint16))
    sig = types.int64(a, a_ofs, b, b_ofs, out, out_ofs, nvec, klo, khi)
    return sig, _sum_argmin_codegen()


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
        # the horizontal path's previous vector was stored an instant before: its chunks are
        # loaded as stored and the neighbours come from shuffles; the other directions' were
        # stored a row before, so their neighbours are plain loads shifted by one lane (fewer
        # operations and live registers; the element before each vector is PAD)
        lefts = [cgutils.alloca_once_value(builder, padv)]
        thises = [cgutils.alloca_once_value(builder, _vload(builder, prevs[0], zero, _V16))]
        minus1 = ir.Constant(_I64, -1)
        plus1 = ir.Constant(_I64, 1)
        def chunk(off, keep):
            """One chunk of every direction; ``keep``: the real lanes (last chunk only)."""
            offn = builder.add(off, ir.Constant(_I64, LANES))
            c = builder.zext(_vload(builder, kp, off, _V8), _V16)
            total = None
            for i in range(ndirs):
                if i == 0:
                    th = builder.load(thises[0])
                    nx = _vload(builder, prevs[0], offn, _V16)
                    a1 = builder.shuffle_vector(builder.load(lefts[0]), th, down)
                    a2 = builder.shuffle_vector(th, nx, up)
                else:
                    th = _vload(builder, prevs[i], off, _V16)
                    a1 = _vload(builder, prevs[i], builder.add(off, minus1), _V16)
                    a2 = _vload(builder, prevs[i], builder.add(off, plus1), _V16)
                # min(a1 + P1, a2 + P1) = min(a1, a2) + P1: no lane wraps (PAD + P1 fits)
                m = _umin(builder, th, bases[i])
                m = _umin(builder, m, builder.add(_umin(builder, a1, a2), p1v))
                v = builder.add(c, builder.sub(m, pms[i]))
                if keep is not None:
                    v = builder.select(keep, v, padv)
                _vstore(builder, v, curs[i], off)
                total = v if total is None else builder.add(total, v)
                builder.store(_umin(builder, builder.load(accs[i]), v), accs[i])
                if i == 0:
                    builder.store(th, lefts[0])
                    builder.store(nx, thises[0])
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
def hamming_costs_planes(typingctx, code, planes, r_ofs, out, out_ofs, nvec, k0, k1, invalid):
    """Census costs of one pixel: ``out[out_ofs + k] = popcount(code ^ rcodes[r_ofs + k])`` for
    ``k0 <= k < k1`` and ``invalid`` for the other ``k < LANES * nvec``, from the 8 byte planes
    of ``rcodes`` (a reversed census row, so that the right pixels of increasing ``k`` are
    consecutive): ``planes`` (8, n) uint8, ``planes[p, j]`` byte ``p`` of ``rcodes[j]``.

    ``popcount(a ^ b)`` is the sum over the bytes of ``popcount(a_p ^ b_p)``: in uint8 lanes
    that is 32 disparities per 256-bit operation (LLVM's byte popcount: two table shuffles on
    AVX2, ``vpopcntb`` with AVX-512 BITALG) against 4 in the uint64 lanes used before, whose
    popcount AVX2 also builds from byte shuffles and then has to sum and narrow to bytes
    (Motorcycle, 64 d, an AVX2 EPYC, one thread: 6.0 against 9.1 ms a frame, plus 1.5 ms to
    build the planes). Chunks of 32 lanes, then one of 16 where ``LANES * nvec`` is an odd
    number of 16s; the lanes of chunks that reach outside ``k0 <= k < k1`` are masked.
    """
    _check_arrays(planes=(planes, types.uint8), out=(out, types.uint8))
    sig = types.void(code, planes, r_ofs, out, out_ofs, nvec, k0, k1, invalid)

    def codegen(context, builder, sig, args):
        v_code, a_p, o_r, a_o, o_o, v_n, v_k0, v_k1, v_inv = args
        at = sig.args
        pary = context.make_array(at[1])(context, builder, a_p)
        stride = builder.extract_value(pary.strides, 0)  # bytes between planes (uint8: elements)
        pp = _ptr(context, builder, at[1], a_p, _as_i64(builder, o_r))
        op = _ptr(context, builder, at[3], a_o, _as_i64(builder, o_o))
        code = context.cast(builder, v_code, at[0], types.uint64)
        inv8 = context.cast(builder, v_inv, at[8], types.uint8)
        k0 = _as_i64(builder, v_k0)
        k1 = _as_i64(builder, v_k1)
        total = builder.mul(_as_i64(builder, v_n), ir.Constant(_I64, LANES))
        i8 = ir.IntType(8)

        def splat8(vty, scalar):
            n = vty.count
            v = builder.insert_element(ir.Constant(vty, ir.Undefined), scalar, ir.Constant(_I32, 0))
            return builder.shuffle_vector(v, ir.Constant(vty, ir.Undefined),
                                          ir.Constant(ir.VectorType(_I32, n), [0] * n))

        def chunk(off, vty):
            n = vty.count
            ctpop = cgutils.get_or_insert_function(builder.module, ir.FunctionType(vty, [vty]),
                                                   f"llvm.ctpop.v{n}i8")
            acc = ir.Constant(vty, [0] * n)
            for p in range(8):
                cb = builder.trunc(builder.lshr(code, ir.Constant(_I64, 8 * p)), i8)
                src = builder.gep(pp, [builder.add(builder.mul(stride, ir.Constant(_I64, p)), off)])
                x = builder.xor(builder.load(builder.bitcast(src, vty.as_pointer()), align=1), splat8(vty, cb))
                acc = builder.add(acc, builder.call(ctpop, [x]))
            dst = builder.bitcast(builder.gep(op, [off]), vty.as_pointer())
            inside = builder.and_(builder.icmp_signed("<=", k0, off),
                                  builder.icmp_signed(">=", k1, builder.add(off, ir.Constant(_I64, n))))
            with builder.if_else(inside) as (then, otherwise):
                with then:
                    builder.store(acc, dst, align=1)
                with otherwise:
                    # lane l is disparity off + l: inside [k0, k1) as bounds relative to off,
                    # clamped to 0..n so that they fit the byte lanes
                    def rel(k):
                        r = builder.sub(k, off)
                        r = builder.select(builder.icmp_signed("<", r, ir.Constant(_I64, 0)), ir.Constant(_I64, 0), r)
                        r = builder.select(builder.icmp_signed(">", r, ir.Constant(_I64, n)), ir.Constant(_I64, n), r)
                        return splat8(vty, builder.trunc(r, i8))

                    lane = ir.Constant(vty, list(range(n)))
                    ok = builder.and_(builder.icmp_unsigned(">=", lane, rel(k0)),
                                      builder.icmp_unsigned("<", lane, rel(k1)))
                    builder.store(builder.select(ok, acc, splat8(vty, inv8)), dst, align=1)

        v32 = ir.VectorType(i8, 32)
        n32 = builder.udiv(total, ir.Constant(_I64, 32))
        with cgutils.for_range(builder, n32) as loop:
            chunk(builder.mul(loop.index, ir.Constant(_I64, 32)), v32)
        tail = builder.icmp_unsigned("!=", builder.urem(total, ir.Constant(_I64, 32)), ir.Constant(_I64, 0))
        with builder.if_then(tail):
            chunk(builder.mul(n32, ir.Constant(_I64, 32)), ir.VectorType(i8, 16))
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def lr_window_step(typingctx, cost, c_ofs, wmin, warg, nvec, klo, khi):
    """One left pixel ``x`` of the left-right check's right-referenced WTA, as a sliding window.

    ``wmin``, ``warg`` (``LANES * nvec`` uint16): lane ``k`` holds the running minimum and its
    first ``k`` of right column ``x - dmin - k`` over the left pixels before ``x``. The step
    shifts both up by one lane (lane ``k`` takes lane ``k - 1``: the same right column; lane 0
    starts at 0xFFFF / 255), then takes ``cost[c_ofs + k]`` where it is strictly smaller, for
    ``klo <= k <= khi`` (signed int16 bounds; ``klo > khi``: none). A right column meets its
    candidates in increasing ``k`` (``x = xr + dmin + k``), so the strict test keeps the first
    minimum, as the keys ``cost << 8 | k`` of ``lr_check_row`` do (the sums must stay below
    0xFFFF). Chunks are loaded and stored where they were stored (no store-forwarding stalls),
    the shift comes from lane shuffles.

    Returns
    -------
    int64
        The argument held by the last lane before the shift (right column ``x - dmin - LANES *
        nvec``, which leaves the window).
    """
    _check_arrays(cost=(cost, types.uint16), wmin=(wmin, types.uint16), warg=(warg, types.uint16))
    sig = types.int64(cost, c_ofs, wmin, warg, nvec, klo, khi)

    def codegen(context, builder, sig, args):
        a_c, o_c, a_m, a_i, v_n, v_lo, v_hi = args
        at = sig.args
        cp = _ptr(context, builder, at[0], a_c, _as_i64(builder, o_c))
        mp = _ptr(context, builder, at[2], a_m, ir.Constant(_I64, 0))
        ip = _ptr(context, builder, at[3], a_i, ir.Constant(_I64, 0))
        n = _as_i64(builder, v_n)
        lo = _splat(builder, _as_i16(builder, v_lo))
        hi = _splat(builder, _as_i16(builder, v_hi))
        lane = ir.Constant(_V16, list(range(LANES)))
        down = ir.Constant(ir.VectorType(_I32, LANES), [LANES - 1 + i for i in range(LANES)])
        # carries: the previous chunk's old vectors (before chunk 0: the fresh lane values)
        cm = cgutils.alloca_once_value(builder, ir.Constant(_V16, [0xFFFF] * LANES))
        ci = cgutils.alloca_once_value(builder, ir.Constant(_V16, [255] * LANES))
        with cgutils.for_range(builder, n) as loop:
            off = builder.mul(loop.index, ir.Constant(_I64, LANES))
            om = _vload(builder, mp, off, _V16)
            oi = _vload(builder, ip, off, _V16)
            sm = builder.shuffle_vector(builder.load(cm), om, down)
            si = builder.shuffle_vector(builder.load(ci), oi, down)
            builder.store(om, cm)
            builder.store(oi, ci)
            k = builder.add(lane, _splat(builder, builder.trunc(off, _I16)))
            ok = builder.and_(builder.icmp_signed(">=", k, lo), builder.icmp_signed("<=", k, hi))
            s = _vload(builder, cp, off, _V16)
            better = builder.and_(ok, builder.icmp_unsigned("<", s, sm))
            _vstore(builder, builder.select(better, s, sm), mp, off)
            _vstore(builder, builder.select(better, k, si), ip, off)
        last = builder.extract_element(builder.load(ci), ir.Constant(_I32, LANES - 1))
        return builder.zext(last, _I64)

    return sig, codegen
