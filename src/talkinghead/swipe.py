"""SWIPE' pitch tracking in numpy and numba, equal to SPTK's ``swipe`` (``pysptk.swipe``).

SPTK's SWIPE' (``bin/pitch/swipe/swipe.c`` with ``vector.c`` and its own radix-2 ``fftr``)
rebuilds everything that does not depend on the signal on every call: the window sizes, the
pitch candidates, the ERB frequencies and, above all, the pitch-strength kernels of its
``Sadd`` (one ``cos`` per candidate, prime and ERB bin), about 21 ms of fixed cost per call.
:func:`swipe` runs the same algorithm step for step, in the same floating-point operation
order, and keeps the signal-independent parts in a plan cached per (sample rate, hop, F0
range): the windows, candidates, ``d``, ERB frequencies, primes, normalised kernels, the
spline's decomposition and query points on each window's FFT grid, the sine table of SPTK's
FFT and the tables of the final parabolic search. What is left per call (SPTK's FFT of every
frame, the clamped cubic spline through its magnitudes, the kernel products, the time
interpolation) runs in numba kernels, batched over frames, with no fast-math, so that no
operation is reordered or fused: the strength matrix equals SPTK's bit for bit (checked
against SPTK's source built here), and so does the track. SPTK's quirks are kept: the
spline's cubic term is a product where Numerical Recipes has a sum, the parabola's abscissae
are those of the first three candidates for every frame, and a maximum at either end of the
candidates gives the lowest candidate.

Departures from SPTK, both where SPTK reads past the end of an array (undefined behaviour,
seen with valgrind; SPTK's tracks then depend on what lies in memory there, and differ from
process to process):

- a signal shorter than half the largest window (1024 samples at 16 kHz for ``f0_min`` 60 Hz)
  is read as zeros beyond its end (SPTK's first loudness frame reads past it);
- ERB bins above the last FFT bin of a window (``f0_min`` sets where the ERB bins end: at
  16 kHz, 60 Hz is clear of it, 70 Hz is not; :attr:`_Plan.beyond_grid` tells) take the
  spline's last interval (SPTK reads one magnitude, frequency and curvature past its arrays).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np

from talkinghead.errors import InputError

_DERBS = 0.1
_POLYV = 0.0013028
_DLOG2P = 0.0104167
_YP1 = 2.0  # the spline's end slopes (vector.h)
_YPN = 2.0
_CACHE_SIZE = 16


def _log2(v: float) -> float:
    """SPTK's ``swipe_log2``: ``log(v) / log(2)`` (not ``log2``)."""
    return math.log(v) / math.log(2.0)


def _round(v: float) -> float:
    """C's ``round``: halves away from zero."""
    return math.floor(v + 0.5) if v >= 0 else math.ceil(v - 0.5)


def _hz2erb(hz: float) -> float:
    return 21.4 * math.log10(1.0 + hz / 229.0)


def _erb2hz(erb: float) -> float:
    return (math.pow(10, erb / 21.4) - 1.0) * 229.0


@dataclass(frozen=True)
class _Window:
    """One analysis window size: its loudness, kernels and time interpolation constants."""

    w: int
    hann: np.ndarray  # (w,)
    sintbl: np.ndarray  # SPTK's sine table for FFT size w
    # spline through the w2 FFT magnitudes (grid f = i * fstep), queried at the ERB bins
    dx: np.ndarray  # (w2 - 1,) f[i + 1] - f[i]
    dx2: np.ndarray  # (w2,) f[i + 1] - f[i - 1] (entries 1 .. w2 - 2 used)
    sig: np.ndarray  # (w2,) decomposition's sig
    p: np.ndarray  # (w2,) decomposition's p
    y2d: np.ndarray  # (w2,) decomposition's y2 before back-substitution
    hi: np.ndarray  # (n_erb,) int64: upper grid index of each ERB bin's interval
    qa: np.ndarray  # (n_erb,) the query's a
    qb: np.ndarray  # (n_erb,) b
    qa3: np.ndarray  # (n_erb,) a^3 - a
    qb3: np.ndarray  # (n_erb,) b^3 - b
    qhh: np.ndarray  # (n_erb,) h * h
    lo: int  # first candidate row of S this window adds to
    kernels: np.ndarray  # (psz, n_erb) normalised pitch-strength kernels
    mu: np.ndarray  # (psz,) the window's weight per candidate
    dtp: float  # w2 / sr, seconds between loudness frames


@dataclass(frozen=True)
class _Plan:
    sr: int
    hop: int
    dt: float
    pc: np.ndarray  # (n_pc,) candidate pitches, Hz
    windows: tuple[_Window, ...]
    lu: tuple[tuple[float, ...], ...]  # the parabola fit's LU factors (fixed: SPTK's ntc)
    ntc_pow: tuple[tuple[float, ...], ...]  # pow(ntc[i], 2) and ntc[i], i = 0..2
    search_v: np.ndarray  # (n_pc, search) abscissae of the parabolic search, per maxi
    search_v2: np.ndarray  # (n_pc, search) their squares (pow(v, 2))
    search_f0: np.ndarray  # (n_pc, search) the F0 (Hz) each search step gives
    beyond_grid: bool  # some ERB bin lies above a window's last FFT bin (see the module notes)


def _primes(n: int) -> np.ndarray:
    """SPTK's ``sieve`` on ``onesiv(n)`` with its "1 acts prime" hack: ``(n + 1,)`` bool,
    entry ``h`` tells whether harmonic ``h`` gets a kernel lobe (entry 0 unused)."""
    ones = np.ones(n, dtype=bool)  # ones[i]: number i + 1
    if n:
        ones[0] = False
    for i in range(1, int(math.floor(math.sqrt(n)))):
        if ones[i]:
            ones[i + i + 1 :: i + 1] = False
    if n:
        ones[0] = True
    return np.concatenate([[False], ones])


def _kernels(pc: np.ndarray, f_erbs: np.ndarray, n_primes: int) -> np.ndarray:
    """SPTK ``Sadd``'s normalised kernels for the candidates ``pc``: ``(len(pc), n_erb)``."""
    is_prime = _primes(n_primes)
    env = np.sqrt(1.0 / f_erbs)
    out = np.zeros((pc.size, f_erbs.size))
    two_pi = 2.0 * math.pi
    for i, pci in enumerate(pc.tolist()):
        q = f_erbs / pci
        cosq = np.fromiter((math.cos(two_pi * v) for v in q.tolist()), float, q.size)
        kern = np.zeros(q.size)
        # SPTK loops over every prime h; only those within 0.75 of q touch bin k (at most
        # two), in ascending order: a peak assigns, a valley adds half. Three candidates, so
        # that SPTK's own rounding of |q - h| decides at the edges.
        base = np.floor(q - 0.75).astype(np.int64)
        for step in (0, 1, 2):
            h = base + step
            ok = (h >= 1) & (h <= n_primes)
            ok[ok] = is_prime[h[ok]]
            td = np.abs((q - (h - 1)) - 1.0)
            peak = ok & (td < 0.25)
            valley = ok & ~peak & (td < 0.75)
            kern[peak] = cosq[peak]
            kern[valley] = kern[valley] + cosq[valley] / 2.0
        kern = kern * env
        pos = np.where(kern > 0.0, kern * kern, 0.0)
        norm = math.sqrt(float(np.add.accumulate(pos)[-1]))
        out[i] = kern / norm
    return out


def _sin_table(m: int) -> np.ndarray:
    """SPTK ``fft``/``fftr``'s sine table for FFT size ``m`` (3/4 period + 1 entries)."""
    arg = math.pi / m * 2
    tbl = np.array([0.0] + [math.sin(arg * float(j)) for j in range(1, m - m // 4 + 1)])
    tbl[m // 2] = 0.0
    return tbl


def _spline_constants(f: np.ndarray) -> tuple[np.ndarray, ...]:
    """The signal-independent half of ``vector.c``'s ``spline`` on the grid ``f``."""
    n = f.size
    fl = f.tolist()
    dx = np.array([fl[i + 1] - fl[i] for i in range(n - 1)])
    dx2 = np.zeros(n)
    sig = np.zeros(n)
    p = np.zeros(n)
    y2d = np.zeros(n)
    y2d[0] = -0.5
    for i in range(1, n - 1):
        dx2[i] = fl[i + 1] - fl[i - 1]
        sig[i] = (fl[i] - fl[i - 1]) / dx2[i]
        p[i] = sig[i] * y2d[i - 1] + 2.0
        y2d[i] = (sig[i] - 1.0) / p[i]
    return dx, dx2, sig, p, y2d


def _bisect(f: np.ndarray, key: float) -> int:
    """``vector.c``'s ``bisectv``: :func:`_bilook` from its start (``lo`` 1)."""
    return _bilook(f, key, 2)


def _bilook(f: np.ndarray, key: float, lo: int) -> int:
    """``vector.c``'s ``bilookv``."""
    hi = f.size
    lo -= 1
    while hi - lo > 1:
        md = (hi + lo) >> 1
        if f[md] > key:
            hi = md
        else:
            lo = md
    return hi


def _queries(f: np.ndarray, f_erbs: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per ERB bin: the spline interval (``hi``) and ``splinv``'s signal-independent terms; and
    whether some bin lies above the grid's last point."""
    his = []
    hi = _bisect(f, float(f_erbs[0]))
    his.append(hi)
    for val in f_erbs[1:].tolist():
        hi = _bilook(f, val, hi)
        his.append(hi)
    hi_arr = np.array(his, dtype=np.int64)
    beyond = bool(hi_arr.max() >= f.size)
    hi_arr = np.minimum(hi_arr, f.size - 1)  # see the module notes
    qa, qb, qa3, qb3, qhh = (np.zeros(f_erbs.size) for _ in range(5))
    for k, (h_i, val) in enumerate(zip(hi_arr.tolist(), f_erbs.tolist(), strict=True)):
        xh, xl = float(f[h_i]), float(f[h_i - 1])
        h = xh - xl
        a = (xh - val) / h
        b = (val - xl) / h
        qa[k], qb[k] = a, b
        qa3[k], qb3[k] = a * a * a - a, b * b * b - b
        qhh[k] = h * h
    return hi_arr, qa, qb, qa3, qb3, qhh, beyond


@lru_cache(maxsize=_CACHE_SIZE)
def _plan(sr: int, hop: int, f0_min: float, f0_max: float) -> _Plan:
    """Everything of SPTK's ``swipe`` that does not depend on the signal."""
    dt = float(hop) / float(sr)
    nyquist = sr / 2.0
    nyquist2 = float(sr)
    nyquist16 = sr * 8.0
    f0_max = min(f0_max, nyquist)
    n_ws = int(_round(_log2(nyquist16 / f0_min) - _log2(nyquist16 / f0_max)) + 1)
    if n_ws < 2:  # SPTK would read past its window list
        raise InputError(f"swipe needs an F0 range of at least ~1.5x, got {f0_min}-{f0_max} Hz")
    ws = [int(math.pow(2, _round(_log2(nyquist16 / f0_min))) / math.pow(2, i)) for i in range(n_ws)]
    n_pc = int(math.ceil((_log2(f0_max) - _log2(f0_min)) / _DLOG2P))
    pc = np.zeros(n_pc)
    d = np.zeros(n_pc)
    td = 0.0
    for i in range(n_pc - 1, -1, -1):
        td = _log2(f0_min) + (i * _DLOG2P)
        pc[i] = math.pow(2, td)
        d[i] = 1.0 + td - _log2(nyquist16 / ws[0])
    n_erb = int(math.ceil((_hz2erb(nyquist) - _hz2erb(math.pow(2, td) / 4)) / _DERBS))
    e0 = _hz2erb(f0_min / 4.0)
    f_erbs = np.array([_erb2hz(e0 + (i * _DERBS)) for i in range(n_erb)])
    n_primes = int(math.floor(f_erbs[-1] / pc[0] - 0.75))
    windows = []
    beyond_grid = False
    for n, w in enumerate(ws):
        w2 = w // 2
        if n == 0:
            lo, hi = 0, _bisect(d, 2.0)
            mu = 1.0 - np.abs(d[lo:hi] - 1.0)
        else:
            lo = _bisect(d, float(n))
            hi = _bisect(d, float(n + 2)) if n < n_ws - 1 else n_pc
            mu = 1.0 - np.abs(d[lo:hi] - (n + 1))
        fstep = nyquist / w2
        f = np.array([i * fstep for i in range(w2)])
        hann = np.array([0.5 - (0.5 * math.cos(2.0 * math.pi * (i / w))) for i in range(w)])
        dx, dx2, sig, p, y2d = _spline_constants(f)
        hi_arr, qa, qb, qa3, qb3, qhh, beyond = _queries(f, f_erbs)
        beyond_grid = beyond_grid or beyond
        windows.append(
            _Window(
                w=w,
                hann=hann,
                sintbl=_sin_table(w),
                dx=dx,
                dx2=dx2,
                sig=sig,
                p=p,
                y2d=y2d,
                hi=hi_arr,
                qa=qa,
                qb=qb,
                qa3=qa3,
                qb3=qb3,
                qhh=qhh,
                lo=lo,
                kernels=_kernels(pc[lo:hi], f_erbs, n_primes),
                mu=mu,
                dtp=w2 / nyquist2,
            )
        )
    lu, ntc_pow = _fit_constants(pc)
    search = int(_round((_log2(pc[2]) - _log2(pc[0])) / _POLYV + 1.0))
    sv = np.zeros((n_pc, search))
    sv2 = np.zeros((n_pc, search))
    sf0 = np.zeros((n_pc, search))
    for m in range(1, n_pc - 1):
        tc2 = 1.0 / pc[m]
        log2pc = _log2(pc[m - 1])
        for i in range(search):
            v = ((1.0 / math.pow(2, i * _POLYV + log2pc)) / tc2 - 1) * 2 * math.pi
            sv[m, i] = v
            sv2[m, i] = math.pow(v, 2)
            sf0[m, i] = math.pow(2, log2pc + (i * _POLYV))
    return _Plan(sr, hop, dt, pc, tuple(windows), lu, ntc_pow, sv, sv2, sf0, beyond_grid)


def _fit_constants(pc: np.ndarray) -> tuple[tuple[tuple[float, ...], ...], tuple]:
    """``pitch``'s parabola abscissae (SPTK's fixed ``ntc``) and ``dgels``' LU factors."""
    tc2 = 1.0 / pc[1]
    ntc = [
        ((1.0 / pc[0]) / tc2 - 1.0) * 2.0 * math.pi,
        (tc2 / tc2 - 1.0) * 2.0 * math.pi,
        ((1.0 / pc[2]) / tc2 - 1.0) * 2.0 * math.pi,
    ]
    x1 = x2 = x3 = x4 = 0.0
    for v in ntc:
        x1 += math.pow(v, 1.0)
        x2 += math.pow(v, 2.0)
        x3 += math.pow(v, 3.0)
        x4 += math.pow(v, 4.0)
    a = [[x4, x3, x2], [x3, x2, x1], [x2, x1, 3.0]]
    for k in range(2):
        for i in range(k + 1, 3):
            q = a[i][k] / a[k][k]
            for j in range(k + 1, 3):
                a[i][j] -= q * a[k][j]
            a[i][k] = q
    ntc_pow = tuple((math.pow(v, 2.0), math.pow(v, 1.0)) for v in ntc)
    return tuple(tuple(r) for r in a), ntc_pow


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _fft_frames(x: np.ndarray, y: np.ndarray, tbl: np.ndarray, tsize: int) -> None:
    """SPTK's radix-2 ``fft`` in place on ``x + iy``, ``(m, frames)``: one transform per column
    (the columns are the innermost loop, so that the same operations run side by side)."""
    m, nf = x.shape
    lf = tsize // m
    lmx = m
    while True:
        lix = lmx
        lmx //= 2
        if lmx <= 1:
            break
        s = 0
        c = tsize // 4
        for j in range(lmx):
            cv = tbl[c]
            sv = tbl[s]
            for pos in range(j, j + m - lix + 1, lix):
                xa, xb, ya, yb = x[pos], x[pos + lmx], y[pos], y[pos + lmx]
                for f in range(nf):
                    t1 = xa[f] - xb[f]
                    t2 = ya[f] - yb[f]
                    xa[f] += xb[f]
                    ya[f] += yb[f]
                    xb[f] = cv * t1 + sv * t2
                    yb[f] = cv * t2 - sv * t1
            s += lf
            c += lf
        lf += lf
    for pos in range(0, m, 2):
        xa, xb, ya, yb = x[pos], x[pos + 1], y[pos], y[pos + 1]
        for f in range(nf):
            t1 = xa[f] - xb[f]
            t2 = ya[f] - yb[f]
            xa[f] += xb[f]
            ya[f] += yb[f]
            xb[f] = t1
            yb[f] = t2
    j = 0
    mv2 = m // 2
    for lmx in range(m - 1):
        if lmx < j:
            for f in range(nf):
                t1 = x[lmx, f]
                t2 = y[lmx, f]
                x[lmx, f] = x[j, f]
                y[lmx, f] = y[j, f]
                x[j, f] = t1
                y[j, f] = t2
        li = mv2
        while li <= j:
            j -= li
            li //= 2
        j += li


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _loudness(
    x: np.ndarray,
    w: int,
    hann: np.ndarray,
    tbl: np.ndarray,
    dx: np.ndarray,
    dx2: np.ndarray,
    sig: np.ndarray,
    p: np.ndarray,
    y2d: np.ndarray,
    hi: np.ndarray,
    qa: np.ndarray,
    qb: np.ndarray,
    qa3: np.ndarray,
    qb3: np.ndarray,
    qhh: np.ndarray,
) -> np.ndarray:
    """SPTK ``loudness``: normalised ERB loudness ``(n_erb, frames)`` (transposed), frames
    ``ceil(N / (w/2)) + 1`` at hop w/2, the first centred on sample 0. Per frame: SPTK's
    ``fftr`` of the Hann-windowed frame, |X| at bins 0 .. w/2 - 1, ``vector.c``'s clamped
    cubic spline through them, queried at the ERB bins, sqrt (NaN -> 0), unit norm."""
    n = x.size
    w2 = w // 2
    nf = (n + w2 - 1) // w2 + 1
    n_erb = hi.size
    # fftr's even/odd split of each windowed frame: re[i] = frame[2i], im[i] = frame[2i + 1];
    # frame f starts at sample (f - 1) * w2, zeros outside the signal (as SPTK's boundary frames)
    xp = np.zeros((nf + 1) * w2)
    xp[w2 : w2 + n] = x
    re = np.empty((w2, nf))
    im = np.empty((w2, nf))
    for i in range(w2):
        h0 = hann[2 * i]
        h1 = hann[2 * i + 1]
        rr, ir = re[i], im[i]
        for f in range(nf):
            rr[f] = xp[f * w2 + 2 * i] * h0
            ir[f] = xp[f * w2 + 2 * i + 1] * h1
    _fft_frames(re, im, tbl, w)
    a = np.empty((w2, nf))
    r0, i0, a0 = re[0], im[0], a[0]
    for f in range(nf):
        v = r0[f] + i0[f]
        a0[f] = math.sqrt(v * v)
    c = w // 4
    s = 0
    for pp in range(1, w2):
        s += 1
        c += 1
        cv = tbl[c]
        sv = tbl[s]
        rp, ip, rq, iq, ap = re[pp], im[pp], re[w2 - pp], im[w2 - pp], a[pp]
        for f in range(nf):
            yt = ip[f] + iq[f]
            xt = rp[f] - rq[f]
            vr = (rp[f] + rq[f] + cv * yt - sv * xt) * 0.5
            vi = (iq[f] - ip[f] + sv * yt + cv * xt) * 0.5
            ap[f] = math.sqrt(vr * vr + vi * vi)
    # the clamped cubic spline (vector.c spline, after Numerical Recipes)
    u = np.empty((w2, nf))
    y2 = np.empty((w2, nf))
    a1, u0 = a[1], u[0]
    for f in range(nf):
        u0[f] = (3.0 / dx[0]) * ((a1[f] - a0[f]) / dx[0] - _YP1)
    for k in range(1, w2 - 1):
        an, ak, ab, uk, ub = a[k + 1], a[k], a[k - 1], u[k], u[k - 1]
        dxk, dxb, dx2k, sk, pk = dx[k], dx[k - 1], dx2[k], sig[k], p[k]
        for f in range(nf):
            d = (an[f] - ak[f]) / dxk - (ak[f] - ab[f]) / dxb
            uk[f] = (6 * d / dx2k - sk * ub[f]) / pk
    e = w2 - 1
    ae, ab, ub, ye = a[e], a[e - 1], u[e - 1], y2[e]
    for f in range(nf):
        top = (3.0 / dx[e - 1]) * (_YPN - (ae[f] - ab[f]) / dx[e - 1]) - 0.5 * ub[f]
        ye[f] = top / (0.5 * y2d[e - 1] + 1.0)
    for k in range(w2 - 2, -1, -1):
        yk, yn, uk, dk = y2[k], y2[k + 1], u[k], y2d[k]
        for f in range(nf):
            yk[f] = dk * yn[f] + uk[f]
    # splinv at the ERB bins (its cubic term is a product, as in SPTK), sqrt, NaN -> 0
    lt = np.empty((n_erb, nf))
    norm = np.zeros(nf)
    for k in range(n_erb):
        h = hi[k]
        al, ah, yl, yh, lk = a[h - 1], a[h], y2[h - 1], y2[h], lt[k]
        ka, kb, ka3, kb3, khh = qa[k], qb[k], qa3[k], qb3[k], qhh[k]
        for f in range(nf):
            v = ka * al[f] + kb * ah[f] + (ka3 * yl[f] * kb3 * yh[f]) * khh / 6.0
            lk[f] = math.sqrt(v) if v >= 0.0 else 0.0
            norm[f] += lk[f] * lk[f]
    for f in range(nf):
        if norm[f] != 0.0:
            norm[f] = math.sqrt(norm[f])
        else:
            norm[f] = 1.0  # an all-zero frame stays zero (SPTK skips it)
    for k in range(n_erb):
        lk = lt[k]
        for f in range(nf):
            lk[f] /= norm[f]
    return lt


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _strength(kernels: np.ndarray, lt: np.ndarray) -> np.ndarray:
    """``kernels @ lt`` summed over ERB bins in order, as SPTK's ``Sadd``: ``(psz, frames)``.
    Zero kernel entries are skipped (adding their +-0 products changes no sum)."""
    psz, n_erb = kernels.shape
    out = np.zeros((psz, lt.shape[1]))
    for i in range(psz):
        row = out[i]
        for k in range(n_erb):
            kv = kernels[i, k]
            if kv == 0.0:
                continue
            col = lt[k]
            for j in range(row.size):
                row[j] += kv * col[j]
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _add_window(
    s: np.ndarray, sl: np.ndarray, lo: int, mu: np.ndarray, dt: float, dtp: float
) -> None:
    """``Sadd``'s last step: ``sl`` (loudness frames every ``dtp`` s) interpolated onto the
    output frames (every ``dt`` s) with SPTK's own time bookkeeping, times ``mu``, added into
    rows ``lo ..`` of ``s``."""
    n_out = s.shape[1]
    t = 0.0
    tp = 0.0
    k = 0
    for j in range(n_out):
        td = t - tp
        while td >= 0.0:
            k += 1
            tp += dtp
            td -= dtp
        for i in range(mu.size):
            cur = sl[i, k]
            s[lo + i, j] += (cur + (td * (cur - sl[i, k - 1])) / dtp) * mu[i]
        t += dt


def _window_loudness(win: _Window, xs: np.ndarray) -> np.ndarray:
    """:func:`_loudness` of ``xs`` (divided by 32768 already), one window: ``(n_erb, frames)``."""
    return _loudness(
        xs,
        win.w,
        win.hann,
        win.sintbl,
        win.dx,
        win.dx2,
        win.sig,
        win.p,
        win.y2d,
        win.hi,
        win.qa,
        win.qb,
        win.qa3,
        win.qb3,
        win.qhh,
    )


def _strength_matrix(plan: _Plan, xs: np.ndarray, n_out: int) -> np.ndarray:
    """SPTK's pitch-strength matrix ``S``: ``(n_pc, n_out)``, each window's ``Sadd`` in turn."""
    s = np.zeros((plan.pc.size, n_out))
    for win in plan.windows:
        sl = _strength(win.kernels, _window_loudness(win, xs))
        _add_window(s, sl, win.lo, win.mu, plan.dt, win.dtp)
    return s


def _pitch(plan: _Plan, s: np.ndarray, threshold: float) -> np.ndarray:
    """SPTK ``pitch``: the candidate of most strength per frame, refined by a parabola."""
    n_pc, n_out = s.shape
    maxi = np.argmax(s, axis=0)
    maxv = s[maxi, np.arange(n_out)]
    out = np.zeros(n_out)
    voiced = maxv > threshold
    edge = voiced & ((maxi == 0) | (maxi == n_pc - 1))
    out[edge] = plan.pc[0]
    mid = np.nonzero(voiced & ~edge)[0]
    if mid.size:
        m = maxi[mid]
        s0, s1, s2 = s[m - 1, mid], s[m, mid], s[m + 1, mid]
        (a0, p0), (a1, p1), (a2, p2) = plan.ntc_pow
        b0 = ((0.0 + a0 * s0) + a1 * s1) + a2 * s2  # x2y1
        b1 = ((0.0 + p0 * s0) + p1 * s1) + p2 * s2  # x1y1
        b2 = ((0.0 + s0) + s1) + s2  # y1
        lu = plan.lu
        b1 = b1 - lu[1][0] * b0
        b2 = (b2 - lu[2][0] * b0) - lu[2][1] * b1
        b2 = b2 / lu[2][2]
        b1 = (b1 - lu[1][2] * b2) / lu[1][1]
        b0 = ((b0 - lu[0][1] * b1) - lu[0][2] * b2) / lu[0][0]
        v = plan.search_v[m]
        val = ((0.0 + b0[:, None] * plan.search_v2[m]) + b1[:, None] * v) + b2[:, None] * 1.0
        best = np.argmax(val, axis=1)
        out[mid] = plan.search_f0[m, best]
    return out


def swipe(
    x: np.ndarray,
    sr: int,
    hop: int,
    f0_min: float,
    f0_max: float,
    threshold: float = 0.3,
) -> np.ndarray:
    """SWIPE' F0 track of ``x`` (``(N,)``, any scale: divided by 32768 as SPTK does) at
    ``sr`` Hz: ``(ceil(N / hop),)`` Hz, 0 unvoiced, frame ``k`` at sample ``k * hop``; the
    same as ``pysptk.swipe(x, sr, hop, min=f0_min, max=f0_max, threshold=threshold,
    otype="f0")``. The signal-independent work is cached per ``(sr, hop, f0_min, f0_max)``
    (see the module notes); ``f0_max`` above the Nyquist rate is lowered to it, as in SPTK."""
    x = np.asarray(x)
    if x.ndim != 1:
        raise InputError(f"swipe needs a 1-D signal, got shape {x.shape}")
    if not np.issubdtype(x.dtype, np.number) or np.iscomplexobj(x):
        raise InputError(f"swipe needs a real numeric signal, got dtype {x.dtype}")
    if int(sr) != sr or sr <= 0 or int(hop) != hop or hop <= 0:
        raise InputError(f"swipe needs a positive integer sample rate and hop, got {sr}, {hop}")
    if not 0 < f0_min < f0_max or not math.isfinite(f0_max):
        raise InputError(f"swipe needs 0 < f0_min < f0_max, got {f0_min}, {f0_max}")
    if hop > sr:
        raise InputError(f"swipe's hop ({hop} samples) is longer than one second at {sr} Hz")
    xs = np.asarray(x, dtype=np.float64) / 32768.0
    if not np.all(np.isfinite(xs)):
        raise InputError("swipe needs a finite signal (no NaN or infinity)")
    n_out = -(-xs.size // int(hop))
    if n_out == 0:
        return np.zeros(0)
    plan = _plan(int(sr), int(hop), float(f0_min), float(f0_max))
    return _pitch(plan, _strength_matrix(plan, xs, n_out), float(threshold))
