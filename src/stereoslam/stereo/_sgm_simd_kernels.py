"""SGM's inner loops written as LLVM vector code (numba ``@intrinsic`` functions).

:func:`path_update4` (and :func:`path_update2`) update the path vectors of one pixel for the
directions of one sweep,
``L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d-1) + P1, L_r(p-r, d+1) + P1, pm + P2) - pm``
(``pm = min_k L_r(p-r, k)``), in chunks of :data:`LANES` uint16 lanes, store their sum and
return their minima; :func:`row_argmin` and :func:`lr_window_step` are the winner-take-all
and the left-right check's per-pixel steps (``lr_block_row<n>``: the check's window over a
whole row). They replace numba loops over the disparities that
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
:func:`sweep_row4` / :func:`sweep_row2` (what the sweeps call) run the same per-pixel code for a
whole row, with the pixel loop in vector code too, and update the other directions' vectors in
place (one slot per column instead of a previous and a current row: half the state, and a new
vector is stored into cache lines its previous one was just loaded from); their ``d - 1``
neighbours then come from the chunk before as loaded (a shuffle), as the horizontal path's do.
In the second half of a fused sweep :func:`sweep_row4_plus` also adds the other sweep's stored
sums of the row, and the winner search reads the total only (:func:`row_argmin3`).

Measured and rejected (Art and KITTI 000046, 80 d, one thread, an AVX2 EPYC; the sweep and the
census cost kernels run at about 3.5 instructions a cycle, so only fewer instructions help):
the horizontal direction in a pass of its own per pixel, before the other three (fewer live
vector registers, fewer spills, but one more cost load per chunk: 1.06x the time of
``_match_sgm`` on Art); the pixel loop specialised on the first row, the non-temporal flag and
``hv_shift`` (0.97-1.02x per row, within the noise); the chunk loop unrolled for 1..8 chunks
(0.8-0.9x for 1-3 chunks, 1.05-1.1x for 4-5); census costs from nibble planes of the right row
with per-pixel ``vpshufb`` tables (half the vector operations, twice the unaligned loads:
1.28x), or with carry-save adders over the 6 byte planes first (half the ``vpshufb``: 0.99x);
the winner search's per-lane smallest sum, first ``k`` and second smallest tracked inside
:func:`sweep_row4_plus`'s chunk loop on the sums already in registers, with the reductions
at the end of each pixel, so that the winner search no longer reads ``srow`` (1.023x the time
of ``_match_sgm`` over the 11 real scenes, two threads: the sweep's chunk loop already keeps
more vectors live than AVX2 has registers); the second smallest as ``max(m, min(sec, s))``
without a select on the comparison (0.99x, within the noise); in the winner search, the
candidate indices carried from chunk to chunk (``k += 16``) and the second smallest as
``min(sec, max(s, m))`` (more live vectors: spills, 1.4x the winner search's time on 80 d);
the left-right window (``lr_block_row<n>``) in passes of at most three chunks over the row, the
chunk between two passes kept per block in memory, so that no window vector spills (1.14-1.36x:
every pass reads the row's sums from L2 again; the old code's cost per pixel and chunk rises
with ``nvec`` for that reason, not for its spills); the scalar tests of the winner search
(uniqueness, subpixel) for four pixels in vector lanes without branches (0.998x), or with the
left-right test and the loads of the sums beside the winner fused into the winner search's loop
(1.06x: the loads wait for each pixel's reductions); ``(h + v) * hv_weight`` by one
``vpmullw`` (LLVM reloads the shift count every chunk: 0.996x, within the noise); the adaptive
P2 of ``_row_p2`` computed per pixel (truncated float32 quotients, exact, 8 lanes) instead of
its table's four scalar loads (0.87x the time of ``_row_p2``, 0.3 % of the total: the divisions
cost about what the loads did).

Kept (``_match_sgm`` over the 11 real scenes, two threads, bit-identical): the winner search's
smallest sum and its first ``k`` from one reduction of 32-bit keys ``k | sum << 16`` (three
dependent reductions before), the per-lane update as ``mn = min(s, m)``, ``keep = mn == m`` (a
comparison less), then three pixels a call (:func:`row_argmin3`), whose vectors fit the
registers inside ``sgm_sweep4`` where four pixels' spilled (0.99x, then 0.975x).

Layout the callers guarantee (see :func:`~stereoslam.stereo._sgm_kernels.sgm_sweep4`): vectors
have ``nvec`` chunks (``Dp = LANES * nvec >= D``); a previous path vector is followed by one
more chunk of :data:`PAD_VALUE` (read as the ``d + 1`` neighbour of the last chunk, never
written), and in ``bufs`` (the directions that come from the previous row) preceded by a PAD
lane (the ``d - 1`` neighbour of lane 0, read by a load shifted by one lane, or by
:func:`sweep_row4` as the carried value before the first chunk); lanes ``>= D``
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


def _argmin_codegen(npix=1):
    """Code of :func:`row_argmin` (``npix`` = 1) and :func:`row_argmin3` (3 pixels whose
    independent chains of reductions interleave in the same loops)."""

    def codegen(context, builder, sig, args):
        at = sig.args
        a_a = args[0]
        o_as = args[1 : 1 + npix]
        rest = args[1 + npix :]
        v_n = rest[0]
        v_los = rest[1 : 1 + npix]
        v_his = rest[1 + npix : 1 + 2 * npix]
        aps = [_ptr(context, builder, at[0], a_a, _as_i64(builder, o)) for o in o_as]
        n = _as_i64(builder, v_n)
        los = [_splat(builder, _as_i16(builder, v)) for v in v_los]
        his = [_splat(builder, _as_i16(builder, v)) for v in v_his]
        ones = ir.Constant(_V16, [0xFFFF] * LANES)
        lane = ir.Constant(_V16, list(range(LANES)))

        nm1 = builder.sub(n, ir.Constant(_I64, 1))
        top = builder.mul(nm1, ir.Constant(_I64, LANES))
        zero = ir.Constant(_I64, 0)
        # every candidate but those of the last chunk (the common case): no range masks
        full = ir.Constant(ir.IntType(1), 1)
        for v_lo, v_hi in zip(v_los, v_his, strict=True):
            full = builder.and_(full, builder.and_(builder.icmp_signed("==", _as_i64(builder, v_lo), zero),
                                                   builder.icmp_signed(">=", _as_i64(builder, v_hi), top)))

        def in_range(k, p):
            return builder.and_(builder.icmp_unsigned(">=", k, los[p]), builder.icmp_unsigned("<=", k, his[p]))

        def chunk_loops(body):
            """``body(off, k, masked, p)`` for every chunk and pixel (``masked``: whether the
            lanes must be tested against the ranges; not where all are candidates)."""
            def chunk_k(off):
                return builder.add(lane, _splat(builder, builder.trunc(off, _I16)))

            def run(count, masked):
                with cgutils.for_range(builder, count) as loop:
                    off = builder.mul(loop.index, ir.Constant(_I64, LANES))
                    k = chunk_k(off)
                    for p in range(npix):
                        body(off, k, masked, p)

            with builder.if_else(full) as (then, otherwise):
                with then:
                    run(nm1, False)
                    k = chunk_k(top)
                    for p in range(npix):
                        body(top, k, True, p)
                with otherwise:
                    run(n, True)

        # one pass: per lane the smallest sum, its first k and the second smallest (a tie
        # counts twice)
        vmins = [cgutils.alloca_once_value(builder, ones) for _ in range(npix)]
        vidxs = [cgutils.alloca_once_value(builder, ones) for _ in range(npix)]
        vsecs = [cgutils.alloca_once_value(builder, ones) for _ in range(npix)]

        def sums(off, k, masked, p):
            s = _vload(builder, aps[p], off, _V16)
            if masked:
                s = builder.select(in_range(k, p), s, ones)
            m = builder.load(vmins[p])
            mn = _umin(builder, s, m)
            keep = builder.icmp_unsigned("==", mn, m)  # s >= m: a lane keeps its first minimum
            builder.store(builder.select(keep, _umin(builder, builder.load(vsecs[p]), s), m), vsecs[p])
            builder.store(mn, vmins[p])
            builder.store(builder.select(keep, builder.load(vidxs[p]), k), vidxs[p])

        chunk_loops(sums)
        two = ir.Constant(_V16, [2] * LANES)
        v8 = ir.VectorType(_I32, 8)
        # the 32-bit keys idx | m << 16 of the lanes, in the order of AVX2's in-lane unpacks
        # (vpunpcklwd / vpunpckhwd; the minimum does not depend on the order)
        lo_ix = [i + h * 8 + q * LANES for h in (0, 1) for i in range(4) for q in (0, 1)]
        hi_ix = [i + 4 + h * 8 + q * LANES for h in (0, 1) for i in range(4) for q in (0, 1)]
        reduce32 = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_I32, [v8]),
                                                  "llvm.vector.reduce.umin.v8i32")
        outs = []
        for p in range(npix):
            m = builder.load(vmins[p])
            idx = builder.load(vidxs[p])
            # the smallest sum cb and its first k: the smallest key (one reduction of 32-bit
            # keys, where cb, then the lanes at cb, then their first k took three)
            klo_v = builder.bitcast(builder.shuffle_vector(idx, m, ir.Constant(ir.VectorType(_I32, 16), lo_ix)), v8)
            khi_v = builder.bitcast(builder.shuffle_vector(idx, m, ir.Constant(ir.VectorType(_I32, 16), hi_ix)), v8)
            key = builder.call(reduce32, [_umin(builder, klo_v, khi_v)])
            best = builder.trunc(key, _I16)
            # the competitor: the smallest sum with |k - best| > 1. The three excluded k are
            # in three different lanes, so a lane's smallest sum is a competitor unless its
            # first k is excluded; then its second smallest is (equal to the smallest where
            # the smallest also occurs at another k of the lane, and never at an excluded k).
            # |k - best| <= 1  <=>  k + 1 - best in {0, 1, 2} (in wrapping uint16)
            shift = _splat(builder, builder.sub(ir.Constant(_I16, 1), best))
            near = builder.icmp_unsigned("<=", builder.add(idx, shift), two)
            cand = builder.select(near, builder.load(vsecs[p]), m)
            second = _reduce_umin(builder, cand)
            out = builder.zext(key, _I64)  # best | cb << 16
            outs.append(builder.or_(out, builder.shl(builder.zext(second, _I64), ir.Constant(_I64, 32))))
        if npix == 1:
            return outs[0]
        return context.make_tuple(builder, sig.return_type, outs)

    return codegen


@intrinsic
def row_argmin3(typingctx, s, ofs0, ofs1, ofs2, nvec, klo0, klo1, klo2, khi0, khi1, khi2):
    """:func:`row_argmin` of three pixels in the same loops over the chunks (one pixel's chain
    of dependent reductions leaves the core mostly idle, independent ones overlap): their nine vectors
    of per-lane minima, first ``k`` and second minima, the candidate indices and the loaded
    sums fit AVX2's 16 registers, where four pixels' (``row_argmin4``, before) spilled two of
    them inside ``sgm_sweep4``, each reloaded the next chunk after a store (a store-to-load
    forwarding on the chains: the hottest instructions of the winner search). Three a call
    took ``_match_sgm`` to 0.975x the time of four over the 11 real scenes (two threads, an
    AVX2 EPYC, native); two a call were no faster (0.976x against 0.971-0.976x).

    Returns
    -------
    (int64, int64, int64)
        :func:`row_argmin`'s result of each pixel.
    """
    _check_arrays(s=(s, types.uint16))
    sig = types.UniTuple(types.int64, 3)(s, ofs0, ofs1, ofs2, nvec, klo0, klo1, klo2, khi0, khi1, khi2)
    return sig, _argmin_codegen(3)


@intrinsic
def row_argmin(typingctx, s, ofs, nvec, klo, khi):
    """Winner search over one pixel's summed uint16 cost vector (SGM's WTA).

    Over the candidates ``klo <= k <= khi`` of the ``nvec`` chunks at ``s[ofs:]``, finds the
    smallest sum ``cb``, its first index ``best`` and the smallest sum ``second`` over the
    candidates with ``|k - best| > 1`` (the uniqueness test's competitor; 0xFFFF when there is
    none). Where ``klo = 0`` and all chunks but the last are candidates (every pixel away from
    the borders), the range masks are left out of all but the last chunk. One pass over the
    chunks: per lane the smallest sum, its first ``k`` and the second smallest, from which the
    competitor follows without a second pass (see the code); ``cb`` and ``best`` come from one
    reduction of the 32-bit keys ``k | sum << 16`` of the lanes.

    Returns
    -------
    int64
        ``best | cb << 16 | second << 32``.
    """
    _check_arrays(s=(s, types.uint16))
    return types.int64(s, ofs, nvec, klo, khi), _argmin_codegen(1)


def _emit_paths(builder, ndirs, hp, bp, kp, tp, offs, pm16, base16, p1_16, n, dlast16, stream, inplace=False,
                hv_shift=None, op=None):
    """The code of one pixel's path updates (:func:`path_update4` for ``ndirs`` directions):
    ``hp``, ``bp``: i16 pointers of the horizontal and the other directions' vectors, ``offs``
    their (previous, current) element offsets per direction, ``kp`` / ``tp`` the pixel's cost
    (i8) and sum (i16) pointers, ``pm16`` / ``base16`` the i16 minima and ``pm + P2`` per
    direction, ``n`` the chunks (i64), ``stream`` (i1) non-temporal sums. ``inplace``: each
    direction's new vector overwrites its previous one (the same offsets), so the ``d - 1``
    neighbours of a chunk are loaded by the chunk before, ahead of its store (carried in a
    register) rather than after that store changed them. ``hv_shift`` (i16, or None for 0): the
    horizontal and the vertical vector enter the sum shifted left by it (``SGMConfig.hv_weight
    = 1 << hv_shift``, one vector shift each per chunk). ``op`` (i16 pointer, or None): the
    chunks there are added to the sum before it is stored (:func:`sweep_row4_plus`). Returns
    the packed minima (i64)."""
    pms = [_splat(builder, v) for v in pm16]
    hvs = None if hv_shift is None else _splat(builder, hv_shift)
    bases = [_splat(builder, v) for v in base16]
    # direction 0 (horizontal) lives in hp, the others in bp
    prevs = [builder.gep(hp if i == 0 else bp, [offs[2 * i]]) for i in range(ndirs)]
    curs = [builder.gep(hp if i == 0 else bp, [offs[2 * i + 1]]) for i in range(ndirs)]
    p1v = _splat(builder, p1_16)
    padv = ir.Constant(_V16, [PAD_VALUE] * LANES)
    lane = ir.Constant(_V16, list(range(LANES)))
    down = ir.Constant(ir.VectorType(_I32, LANES), [LANES - 1 + i for i in range(LANES)])
    up = ir.Constant(ir.VectorType(_I32, LANES), [1 + i for i in range(LANES)])
    zero = ir.Constant(_I64, 0)
    # (alloca_once_value: the alloca goes to the entry block, the initial store stays here, so
    # that a caller looping over pixels starts every pixel afresh)
    accs = [cgutils.alloca_once_value(builder, ir.Constant(_V16, [0xFFFF] * LANES))
            for _ in range(ndirs)]
    # the horizontal path's previous vector was stored an instant before: its chunks are
    # loaded as stored and the neighbours come from shuffles; the other directions' were
    # stored a row before, so their neighbours are plain loads shifted by one lane (fewer
    # operations and live registers; the element before each vector is PAD)
    minus1 = ir.Constant(_I64, -1)
    plus1 = ir.Constant(_I64, 1)
    # in place, a chunk's d - 1 neighbours are loaded by the chunk before, before its store
    # (a load instead of two shuffles); the first chunk's here
    lefts = [cgutils.alloca_once_value(builder, padv if i == 0 or not inplace else
                                       _vload(builder, prevs[i], minus1, _V16))
             for i in range(ndirs if inplace else 1)]
    thises = [cgutils.alloca_once_value(builder, _vload(builder, prevs[0], zero, _V16))]
    lanesm1 = ir.Constant(_I64, LANES - 1)
    nontemporal = builder.module.add_metadata([ir.Constant(_I32, 1)])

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
            elif inplace:
                th = _vload(builder, prevs[i], off, _V16)
                a1 = builder.load(lefts[i])
                a2 = _vload(builder, prevs[i], builder.add(off, plus1), _V16)  # not yet overwritten
                # the next chunk's d - 1 neighbours, before this chunk's store overwrites them
                builder.store(_vload(builder, prevs[i], builder.add(off, lanesm1), _V16), lefts[i])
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
            vw = v if hvs is None or i >= 2 else builder.shl(v, hvs)  # hv_weight on h and v
            total = vw if total is None else builder.add(total, vw)
            builder.store(_umin(builder, builder.load(accs[i]), v), accs[i])
            if i == 0:
                builder.store(th, lefts[0])
                builder.store(nx, thises[0])
        if op is not None:  # plus the other sweep's sums of the pixel
            total = builder.add(total, _vload(builder, op, off, _V16))
        p = builder.bitcast(builder.gep(tp, [off]), _V16.as_pointer())
        with builder.if_else(stream) as (then, otherwise):
            with then:
                st = builder.store(total, p, align=32)
                st.set_metadata("nontemporal", nontemporal)
            with otherwise:
                builder.store(total, p, align=1)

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


def _paths_codegen(ndirs):
    """Code of :func:`path_update2` / :func:`path_update4` for ``ndirs`` directions."""

    def codegen(context, builder, sig, args):
        at = sig.args
        a_h, a_b, a_cost, a_tot = args[0:4]
        offs = [_as_i64(builder, v) for v in args[4 : 4 + 2 * ndirs]]
        o_cost, o_tot = (_as_i64(builder, v) for v in args[4 + 2 * ndirs : 6 + 2 * ndirs])
        rest = args[6 + 2 * ndirs :]
        pm16 = [_as_i16(builder, v) for v in rest[0:ndirs]]
        base16 = [_as_i16(builder, v) for v in rest[ndirs : 2 * ndirs]]
        v_p1, v_nvec, v_dlast, v_stream = rest[2 * ndirs :]
        hp = _ptr(context, builder, at[0], a_h, ir.Constant(_I64, 0))
        bp = _ptr(context, builder, at[1], a_b, ir.Constant(_I64, 0))
        kp = _ptr(context, builder, at[2], a_cost, o_cost)
        tp = _ptr(context, builder, at[3], a_tot, o_tot)
        stream = builder.icmp_unsigned("!=", v_stream, ir.Constant(v_stream.type, 0))
        return _emit_paths(builder, ndirs, hp, bp, kp, tp, offs, pm16, base16, _as_i16(builder, v_p1),
                           _as_i64(builder, v_nvec), _as_i16(builder, v_dlast), stream)

    return codegen


def _row_codegen(ndirs, plus=False):
    """Code of :func:`sweep_row2` / :func:`sweep_row4` (``plus``: :func:`sweep_row4_plus`)."""

    def codegen(context, builder, sig, args):
        at = sig.args
        a_h, a_b, a_cost, a_tot, a_p2, a_mins = args[0:6]
        (o_v, o_a, o_b, v_ash, v_bsh, o_mp, o_mc, o_crow, v_w, v_rev, v_first, v_p1, v_nvec,
         v_dlast, v_stream, v_hvs) = args[6:22]
        op0 = _ptr(context, builder, at[22], args[22], ir.Constant(_I64, 0)) if plus else None
        i64 = lambda v: _as_i64(builder, v)  # noqa: E731
        hp = _ptr(context, builder, at[0], a_h, ir.Constant(_I64, 0))
        bp = _ptr(context, builder, at[1], a_b, ir.Constant(_I64, 0))
        kp0 = _ptr(context, builder, at[2], a_cost, i64(o_crow))
        tp0 = _ptr(context, builder, at[3], a_tot, ir.Constant(_I64, 0))
        p2p = _ptr(context, builder, at[4], a_p2, ir.Constant(_I64, 0))
        mpp = _ptr(context, builder, at[5], a_mins, i64(o_mp))
        mcp = _ptr(context, builder, at[5], a_mins, i64(o_mc))
        W = i64(v_w)
        n = i64(v_nvec)
        dp = builder.mul(n, ir.Constant(_I64, LANES))
        bs = builder.add(dp, ir.Constant(_I64, LANES))
        rev = builder.icmp_unsigned("!=", v_rev, ir.Constant(v_rev.type, 0))
        first = builder.icmp_unsigned("!=", v_first, ir.Constant(v_first.type, 0))
        stream = builder.icmp_unsigned("!=", v_stream, ir.Constant(v_stream.type, 0))
        p1_16 = _as_i16(builder, v_p1)
        dlast16 = _as_i16(builder, v_dlast)
        one = ir.Constant(_I64, 1)
        zero = ir.Constant(_I64, 0)
        step = builder.select(rev, ir.Constant(_I64, -1), one)
        wm1 = builder.sub(W, one)
        hmin = cgutils.alloca_once_value(builder, ir.Constant(_I64, 0))
        builder.store(ir.Constant(_I64, 0), hmin)
        ov, oa, ob, ash, bsh = (i64(v) for v in (o_v, o_a, o_b, v_ash, v_bsh))

        def slot(x, shift):
            # (x + shift) mod W for 0 <= x, shift < W
            t = builder.add(x, shift)
            return builder.select(builder.icmp_signed(">=", t, W), builder.sub(t, W), t)

        def field(word, k):
            return builder.trunc(builder.lshr(word, ir.Constant(_I64, 16 * k)), _I16)

        with cgutils.for_range(builder, W) as loop:
            xi = loop.index
            x = builder.select(rev, builder.sub(wm1, xi), xi)
            xp = builder.sub(x, step)
            xq = builder.add(x, step)
            io = builder.and_(xi, one)
            at_start = builder.icmp_signed("==", xi, zero)
            hip = builder.select(at_start, ir.Constant(_I64, 2), builder.xor(io, one))
            hpm = builder.select(at_start, ir.Constant(_I64, 0), builder.load(hmin))
            p2 = builder.load(builder.gep(p2p, [x]))
            vip = builder.select(first, W, x)
            offs = [builder.mul(hip, bs), builder.mul(io, bs),
                    builder.add(ov, builder.mul(vip, bs)), builder.add(ov, builder.mul(x, bs))]
            pm16 = [builder.trunc(hpm, _I16), field(builder.load(builder.gep(mpp, [vip])), 1)]
            if ndirs == 4:
                a_start = builder.or_(first, at_start)
                b_start = builder.or_(first, builder.icmp_signed("==", xi, wm1))
                aip = builder.select(a_start, W, xp)
                bip = builder.select(b_start, W, xq)
                sa = slot(x, ash)
                sb = slot(x, bsh)
                offs += [builder.add(oa, builder.mul(builder.select(a_start, W, sa), bs)),
                         builder.add(oa, builder.mul(sa, bs)),
                         builder.add(ob, builder.mul(builder.select(b_start, W, sb), bs)),
                         builder.add(ob, builder.mul(sb, bs))]
                pm16 += [field(builder.load(builder.gep(mpp, [aip])), 2),
                         field(builder.load(builder.gep(mpp, [bip])), 3)]
            base16 = [builder.add(pm16[k], field(p2, k)) for k in range(ndirs)]
            xo = builder.mul(x, dp)
            m4 = _emit_paths(builder, ndirs, hp, bp, builder.gep(kp0, [xo]), builder.gep(tp0, [xo]), offs,
                             pm16, base16, p1_16, n, dlast16, stream, inplace=True,
                             hv_shift=_as_i16(builder, v_hvs),
                             op=None if op0 is None else builder.gep(op0, [xo]))
            builder.store(m4, builder.gep(mcp, [x]))
            builder.store(builder.and_(m4, ir.Constant(_I64, 0xFFFF)), hmin)
        return context.get_dummy_value()

    return codegen


def _row_signature(args):
    h, b, cost, total, p2q, mins = args[0:6]
    _check_arrays(hbuf=(h, types.uint16), bufs=(b, types.uint16), cost=(cost, types.uint8),
                  total=(total, types.uint16), p2q=(p2q, types.uint64), mins=(mins, types.uint64))
    return types.void(*args)


@intrinsic
def sweep_row4(typingctx, hbuf, bufs, cost, total, p2q, mins, v_ofs, a_ofs, b_ofs, a_shift, b_shift, mp, mc, crow,
               W, reverse, first_row, p1, nvec, dlast, stream, hv_shift):
    """One row of a sweep: :func:`path_update4` for every pixel in the sweep's order, with the
    pixel loop in vector code too (the numba loop around one call per pixel cost about 170
    scalar instructions a pixel, most of them reloads of spilled values and negative-index
    fixes).

    ``v_ofs``, ``a_ofs``, ``b_ofs``: the flat offsets in ``bufs`` of the vertical and the two
    diagonal directions' slots (stride ``LANES * (nvec + 1)``; slot ``W`` the zero vector),
    each updated in place: column ``x`` in slot ``x``, ``(x + a_shift) mod W``,
    ``(x + b_shift) mod W`` (``sgm_sweep4`` chooses the shifts so that the predecessor of
    ``x`` in the row before used the same slot);
    ``mins`` the flat (2, W + 1) uint64 packed minima with the previous / current row at
    ``mp`` / ``mc``, ``p2q`` (W,) uint64 the packed P2 of the row (``_row_p2``), ``cost`` with
    the row's costs at ``crow`` (W, LANES * nvec), ``total`` (W, LANES * nvec) the row's sums;
    ``first_row``: the vertical and diagonal paths start here; ``reverse``: right to left;
    ``hv_shift``: the horizontal and the vertical path costs enter ``total`` times
    ``1 << hv_shift`` (``SGMConfig.hv_weight``; the diagonals' once)."""
    sig = _row_signature((hbuf, bufs, cost, total, p2q, mins, v_ofs, a_ofs, b_ofs, a_shift, b_shift, mp, mc,
                          crow, W, reverse, first_row, p1, nvec, dlast, stream, hv_shift))
    return sig, _row_codegen(4)


@intrinsic
def sweep_row4_plus(typingctx, hbuf, bufs, cost, total, p2q, mins, v_ofs, a_ofs, b_ofs, a_shift, b_shift, mp, mc,
                    crow, W, reverse, first_row, p1, nvec, dlast, stream, hv_shift, other):
    """:func:`sweep_row4` whose ``total`` receives the row's sums plus ``other`` (W, LANES * nvec)
    uint16 (the other sweep's sums of the row, wrapping as uint16), so that the winner search
    then only reads them (:func:`row_argmin3`): the other sweep's sums, stored long before,
    come from memory, and loaded in the sweep's pixel loop their latency hides behind its
    work, where the winner search that added them before waited for them (``_match_sgm``
    0.94-0.95x on Art, Teddy and KITTI 000046, two threads, an AVX2 EPYC)."""
    _check_arrays(other=(other, types.uint16))
    sig = _row_signature((hbuf, bufs, cost, total, p2q, mins, v_ofs, a_ofs, b_ofs, a_shift, b_shift, mp, mc,
                          crow, W, reverse, first_row, p1, nvec, dlast, stream, hv_shift, other))
    return sig, _row_codegen(4, plus=True)


@intrinsic
def sweep_row2_plus(typingctx, hbuf, bufs, cost, total, p2q, mins, v_ofs, a_ofs, b_ofs, a_shift, b_shift, mp, mc,
                    crow, W, reverse, first_row, p1, nvec, dlast, stream, hv_shift, other):
    """:func:`sweep_row2` with ``other`` added, as :func:`sweep_row4_plus`."""
    _check_arrays(other=(other, types.uint16))
    sig = _row_signature((hbuf, bufs, cost, total, p2q, mins, v_ofs, a_ofs, b_ofs, a_shift, b_shift, mp, mc,
                          crow, W, reverse, first_row, p1, nvec, dlast, stream, hv_shift, other))
    return sig, _row_codegen(2, plus=True)


@intrinsic
def sweep_row2(typingctx, hbuf, bufs, cost, total, p2q, mins, v_ofs, a_ofs, b_ofs, a_shift, b_shift, mp, mc, crow,
               W, reverse, first_row, p1, nvec, dlast, stream, hv_shift):
    """:func:`sweep_row4` with the horizontal and the vertical direction only (``a_ofs`` ..
    ``b_shift`` unused)."""
    sig = _row_signature((hbuf, bufs, cost, total, p2q, mins, v_ofs, a_ofs, b_ofs, a_shift, b_shift, mp, mc,
                          crow, W, reverse, first_row, p1, nvec, dlast, stream, hv_shift))
    return sig, _row_codegen(2)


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


def _hamming_planes_intrinsic(nplanes):
    """:func:`hamming_costs_planes` over the first ``nplanes`` byte planes only."""

    def impl(typingctx, code, planes, r_ofs, out, out_ofs, nvec, k0, k1, invalid):
        _check_arrays(planes=(planes, types.uint8), out=(out, types.uint8))
        return types.void(code, planes, r_ofs, out, out_ofs, nvec, k0, k1, invalid), _hamming_codegen(nplanes)

    impl.__name__ = impl.__qualname__ = f"hamming_costs_planes{nplanes}"
    return intrinsic(impl)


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
    return types.void(code, planes, r_ofs, out, out_ofs, nvec, k0, k1, invalid), _hamming_codegen(8)


def _hamming_codegen(nplanes):
    """Code of :func:`hamming_costs_planes` over the first ``nplanes`` planes (the codes'
    other bytes are zero: census codes of at most ``8 * nplanes`` bits)."""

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
            for p in range(nplanes):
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

    return codegen


#: :func:`hamming_costs_planes` for codes of at most 32 / 48 bits (census 5x5 .. 7x7): the
#: byte planes above are all zero and their popcounts are left out
hamming_costs_planes4 = _hamming_planes_intrinsic(4)
hamming_costs_planes6 = _hamming_planes_intrinsic(6)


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

        def run(masked):
            with cgutils.for_range(builder, n) as loop:
                off = builder.mul(loop.index, ir.Constant(_I64, LANES))
                om = _vload(builder, mp, off, _V16)
                oi = _vload(builder, ip, off, _V16)
                sm = builder.shuffle_vector(builder.load(cm), om, down)
                si = builder.shuffle_vector(builder.load(ci), oi, down)
                builder.store(om, cm)
                builder.store(oi, ci)
                k = builder.add(lane, _splat(builder, builder.trunc(off, _I16)))
                s = _vload(builder, cp, off, _V16)
                better = builder.icmp_unsigned("<", s, sm)
                if masked:
                    ok = builder.and_(builder.icmp_signed(">=", k, lo), builder.icmp_signed("<=", k, hi))
                    better = builder.and_(ok, better)
                _vstore(builder, builder.select(better, s, sm), mp, off)
                _vstore(builder, builder.select(better, k, si), ip, off)

        # every lane a candidate (the pixels away from the borders when D fills the chunks):
        # no range masks
        full = builder.and_(builder.icmp_signed("==", _as_i64(builder, v_lo), ir.Constant(_I64, 0)),
                            builder.icmp_signed(">=", _as_i64(builder, v_hi),
                                                builder.sub(builder.mul(n, ir.Constant(_I64, LANES)),
                                                            ir.Constant(_I64, 1))))
        with builder.if_else(full) as (then, otherwise):
            with then:
                run(False)
            with otherwise:
                run(True)
        last = builder.extract_element(builder.load(ci), ir.Constant(_I32, LANES - 1))
        return builder.zext(last, _I64)

    return sig, codegen


#: largest chunk count of :func:`lr_block_row` (its window lives in registers)
LR_ROW_MAX_NVEC = 8


def _lr_block_codegen(nvec):
    """Code of :func:`lr_block_row` for ``nvec`` chunks (blocks of :data:`LANES` left pixels
    unrolled, the window's ``2 (nvec + 1)`` vectors in registers)."""

    def codegen(context, builder, sig, args):
        a_s, a_rk, v_w, v_d, v_dmin = args
        at = sig.args
        sp = _ptr(context, builder, at[0], a_s, ir.Constant(_I64, 0))
        rkp = _ptr(context, builder, at[1], a_rk, ir.Constant(_I64, 0))
        W = _as_i64(builder, v_w)
        D = _as_i64(builder, v_d)
        dmin = _as_i64(builder, v_dmin)
        dp = LANES * nvec
        c64 = lambda v: ir.Constant(_I64, v)  # noqa: E731
        ones = ir.Constant(_V16, [0xFFFF] * LANES)
        sentinel = ones  # the argument of a lane never updated (no candidate yet)
        lane = ir.Constant(_V16, list(range(LANES)))
        rev = ir.Constant(ir.VectorType(_I32, LANES), [LANES - 1 - i for i in range(LANES)])
        nch = nvec + 1
        wm = [cgutils.alloca_once_value(builder, ones) for _ in range(nch)]
        wi = [cgutils.alloca_once_value(builder, sentinel) for _ in range(nch)]
        d16 = _splat(builder, builder.trunc(D, _I16))

        def emit_out(idx, qtop):
            """Right columns ``q - dmin`` of the lanes of ``idx`` (lane ``l``: ``q = qtop - l``)
            into ``rk``: the argument ``x - q`` of their first minimum (255: never updated)."""
            qv = builder.sub(_splat(builder, builder.trunc(qtop, _I16)), lane)
            kv = builder.select(builder.icmp_unsigned("==", idx, sentinel), ir.Constant(_V16, [255] * LANES),
                                builder.sub(idx, qv))
            kr = builder.shuffle_vector(kv, ir.Constant(_V16, ir.Undefined), rev)  # lane l: q = qtop - 15 + l
            x_lo = builder.sub(builder.sub(qtop, c64(LANES - 1)), dmin)
            inside = builder.and_(builder.icmp_signed(">=", x_lo, c64(0)),
                                  builder.icmp_signed("<=", builder.add(x_lo, c64(LANES - 1)),
                                                      builder.sub(W, c64(1))))
            with builder.if_else(inside) as (then, otherwise):
                with then:
                    _vstore(builder, kr, rkp, x_lo)
                with otherwise:
                    with cgutils.for_range(builder, c64(LANES)) as loop:
                        xr = builder.add(x_lo, loop.index)
                        ok = builder.and_(builder.icmp_signed(">=", xr, c64(0)),
                                          builder.icmp_signed("<", xr, W))
                        with builder.if_then(ok):
                            builder.store(builder.extract_element(kr, builder.trunc(loop.index, _I32)),
                                          builder.gep(rkp, [xr]))

        def pixel(x, j, dmask):
            """Left pixel ``x = x0 + j``: lane ``p`` of window chunk ``c`` is right column ``q =
            x0 + 15 - 16 c - p`` (``+ dmin``), i.e. candidate ``k = 16 c + p - 15 + j`` of x."""
            base = builder.mul(x, c64(dp))
            xv = _splat(builder, builder.trunc(x, _I16))
            for c in range(nch):
                if c == nvec and j == LANES - 1:
                    continue  # no candidate of x in this chunk
                if c == 0:  # lanes p < 15 - j: k < 0
                    first = _vload(builder, sp, base, _V16)
                    idx = [p if p < LANES - 1 - j else LANES + p - (LANES - 1) + j for p in range(LANES)]
                    s = builder.shuffle_vector(ones, first, ir.Constant(ir.VectorType(_I32, LANES), idx))
                elif c == nvec:  # lanes p >= 15 - j: k >= Dp
                    last = _vload(builder, sp, builder.add(base, c64(dp - LANES)), _V16)
                    idx = [p + 1 + j if p < LANES - 1 - j else LANES + p for p in range(LANES)]
                    s = builder.shuffle_vector(last, ones, ir.Constant(ir.VectorType(_I32, LANES), idx))
                else:
                    s = _vload(builder, sp, builder.add(base, c64(LANES * c - (LANES - 1) + j)), _V16)
                if dmask and c >= nvec - 1:
                    kc = ir.Constant(_V16, [(LANES * c + p - (LANES - 1) + j) & 0xFFFF for p in range(LANES)])
                    # k >= D (signed: the k < 0 lanes are already masked)
                    s = builder.select(builder.icmp_signed(">=", kc, d16), ones, s)
                m = builder.load(wm[c])
                mn = _umin(builder, s, m)
                keep = builder.icmp_unsigned("==", mn, m)  # s >= m: a lane keeps its first minimum
                builder.store(mn, wm[c])
                builder.store(builder.select(keep, builder.load(wi[c]), xv), wi[c])

        def run(dmask):
            nblocks = builder.udiv(builder.add(W, c64(LANES - 1)), c64(LANES))
            with cgutils.for_range(builder, nblocks) as loop:
                x0 = builder.mul(loop.index, c64(LANES))
                with builder.if_then(builder.icmp_signed(">", x0, c64(0))):
                    # the last chunk leaves the window (its right columns have had all their
                    # candidates), the others move up one chunk, a fresh one enters
                    emit_out(builder.load(wi[nvec]), builder.sub(builder.sub(x0, c64(1)), c64(dp)))
                    for c in range(nvec, 0, -1):
                        builder.store(builder.load(wm[c - 1]), wm[c])
                        builder.store(builder.load(wi[c - 1]), wi[c])
                    builder.store(ones, wm[0])
                    builder.store(sentinel, wi[0])
                full = builder.icmp_signed("<=", builder.add(x0, c64(LANES)), W)
                with builder.if_else(full) as (then, otherwise):
                    with then:
                        for j in range(LANES):
                            pixel(builder.add(x0, c64(j)), j, dmask)
                    with otherwise:
                        for j in range(LANES):
                            x = builder.add(x0, c64(j))
                            with builder.if_then(builder.icmp_signed("<", x, W)):
                                pixel(x, j, dmask)
            # the right columns still in the window after the last block
            x0 = builder.mul(builder.sub(nblocks, c64(1)), c64(LANES))
            for c in range(nch):
                emit_out(builder.load(wi[c]), builder.sub(builder.add(x0, c64(LANES - 1)), c64(LANES * c)))

        with builder.if_else(builder.icmp_signed("==", D, c64(dp))) as (then, otherwise):
            with then:
                run(False)
            with otherwise:
                run(True)
        return context.get_dummy_value()

    return codegen


def _lr_block_intrinsic(nvec):
    def impl(typingctx, srow, rk, W, D, dmin):
        _check_arrays(srow=(srow, types.uint16), rk=(rk, types.uint16))
        return types.void(srow, rk, W, D, dmin), _lr_block_codegen(nvec)

    impl.__name__ = impl.__qualname__ = f"lr_block_row{nvec}"
    return intrinsic(impl)


#: ``lr_block_row<nvec>`` (1 <= nvec <= :data:`LR_ROW_MAX_NVEC`): the loop of
#: :func:`~stereoslam.stereo._sgm_kernels.lr_check_sum_row` over the left pixels of one row, the
#: results of :func:`lr_window_step` per pixel (``rk[xr]``, the first right-referenced winner
#: ``k`` of every right column ``xr`` with a candidate; 255 where a column in the window never
#: had one) with the window in registers, moved a chunk per :data:`LANES` left pixels instead
#: of a lane per pixel: over the block of left pixels ``x0 <= x < x0 + 16``, lane ``p`` of
#: window chunk ``c`` (``nvec + 1`` chunks) holds right column ``x0 + 15 - 16 c - p - dmin``, so
#: pixel ``x0 + j`` meets the window with its sums loaded ``15 - j`` lanes early (unaligned
#: loads from ``srow``, whose stores have long retired; the first and the last chunk from an
#: aligned load and a lane shuffle, so that nothing outside the pixel's own sums is read), and
#: the argument kept is the left pixel ``x`` (``k = x - dmin - xr`` when the column leaves):
#: per chunk a load, a minimum, a compare and a blend, where the window shifted a lane per pixel
#: needed two cross-half shuffles and a candidate index more (``_match_sgm`` 0.96-0.97x over
#: the 11 real scenes, two threads, an AVX2 EPYC, native and haswell; the left-right check of a
#: frame 1.75 -> 1.0 ms on Art, one thread).
#: Arguments ``(srow, rk, W, D, dmin)``: the sums ``srow`` (W, LANES * nvec) uint16 (each <
#: 0xFFFF), ``rk`` (W,) uint16.
lr_block_row1 = _lr_block_intrinsic(1)
lr_block_row2 = _lr_block_intrinsic(2)
lr_block_row3 = _lr_block_intrinsic(3)
lr_block_row4 = _lr_block_intrinsic(4)
lr_block_row5 = _lr_block_intrinsic(5)
lr_block_row6 = _lr_block_intrinsic(6)
lr_block_row7 = _lr_block_intrinsic(7)
lr_block_row8 = _lr_block_intrinsic(8)

