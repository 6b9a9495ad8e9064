"""Compiled helpers of the stream's hot path: CSV rows of numbers, and the largest eigenvalue
of 3x3 covariances.

Number format: C's ``%.16g`` exactly (16 significant digits, correctly rounded, trailing zeros
dropped, fixed notation for decimal exponents -4..15, else ``d.ddde-XX``), NaN as an empty
cell. The digits are ``round(|x| 10^k)`` for an exact power of ten ``10^k`` (k <= 22), computed
exactly with Dekker's two-product. Numbers outside 1e-7 <= |x| < 1e15 (or infinite) are left
to Python: their row is flagged.
"""

from __future__ import annotations

import math

import numpy as np

from .._kernels.jit import inline_kernel, kernel

_ZERO = 48  # ord("0")


@inline_kernel
def _two_product(a, b):
    """p + err == a * b exactly (Dekker's product: no fused multiply-add needed)."""
    p = a * b
    c = 134217729.0 * a
    ah = c - (c - a)
    al = a - ah
    c = 134217729.0 * b
    bh = c - (c - b)
    bl = b - bh
    err = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, err


@inline_kernel
def _round_scaled(a, k):
    """round-half-even(a * 10**k) for 0 <= k <= 22 (10**k exact), computed exactly."""
    p, err = _two_product(a, 10.0 ** k)
    mi = np.int64(math.floor(p))
    frac = (p - mi) + err
    if frac > 0.5:
        mi += 1
        if frac > 1.5:
            mi += 1
    elif frac == 0.5:
        mi += mi & 1
    elif frac < -0.5:
        mi -= 1
    elif frac == -0.5:
        mi -= mi & 1
    return mi


_LOW = 1_000_000_000_000_000  # 1e15: 16 digits
_HIGH = 10_000_000_000_000_000


@inline_kernel
def _below(a, k):
    """a * 10**k < 1e15 exactly."""
    p, err = _two_product(a, 10.0 ** k)
    return p < 1e15 or (p == 1e15 and err < 0.0)


@kernel
def _write_number(x, buf, pos, digits):
    """Write x at buf[pos:] as %.16g does; returns the new position, or -1 when Python must
    format it (``digits`` is scratch space of 16 int64)."""
    if x != x:  # NaN: an empty cell
        return pos
    if x == 0.0:
        if math.copysign(1.0, x) < 0:
            buf[pos] = 45
            pos += 1
        buf[pos] = _ZERO
        return pos + 1
    a = abs(x)
    if not (1e-7 <= a < 1e15):
        return -1
    e = int(math.floor(math.log10(a)))
    m = np.int64(0)
    for _ in range(3):  # log10 may be one off near a power of ten
        k = 15 - e
        if k < 0 or k > 22:
            return -1
        m = _round_scaled(a, k)
        if m >= _HIGH:
            e += 1
        elif m < _LOW:
            e -= 1
        else:
            if m == _LOW and k < 22 and _below(a, k):
                # rounded up to 1e15 from below: the exponent is one less, unless its 16
                # digits round up to 1e16 again (then 1e15 at this exponent is right)
                m2 = _round_scaled(a, k + 1)
                if m2 < _HIGH:
                    m = m2
                    e -= 1
            break
    if not (_LOW <= m < _HIGH):
        return -1
    for i in range(15, -1, -1):
        digits[i] = m % 10
        m //= 10
    last = 15
    while last > 0 and digits[last] == 0:
        last -= 1
    if x < 0:
        buf[pos] = 45
        pos += 1
    if e < -4:  # scientific, as %g does
        buf[pos] = _ZERO + digits[0]
        pos += 1
        if last > 0:
            buf[pos] = 46
            pos += 1
            for i in range(1, last + 1):
                buf[pos] = _ZERO + digits[i]
                pos += 1
        buf[pos] = 101  # e
        buf[pos + 1] = 45  # -
        buf[pos + 2] = _ZERO + (-e) // 10
        buf[pos + 3] = _ZERO + (-e) % 10
        return pos + 4
    if e >= 0:
        for i in range(e + 1):
            buf[pos] = _ZERO + digits[i]
            pos += 1
        if last > e:
            buf[pos] = 46
            pos += 1
            for i in range(e + 1, last + 1):
                buf[pos] = _ZERO + digits[i]
                pos += 1
        return pos
    buf[pos] = _ZERO
    buf[pos + 1] = 46
    pos += 2
    for _ in range(-e - 1):
        buf[pos] = _ZERO
        pos += 1
    for i in range(last + 1):
        buf[pos] = _ZERO + digits[i]
        pos += 1
    return pos


@kernel
def csv_rows(table, labels, label_len, status, open_row, buf, ends, python):
    """Rows ``number,...,number,label,`` + newline (no newline where ``open_row``: the caller
    appends the error text). ``ends[i]`` is where row i ends in ``buf``; ``python[i]`` is set
    when a number of row i must be formatted by Python (the row is then left out). Returns
    the bytes used."""
    pos = 0
    digits = np.empty(16, np.int64)
    for i in range(table.shape[0]):
        start = pos
        python[i] = False
        for j in range(table.shape[1]):
            if j:
                buf[pos] = 44
                pos += 1
            p = _write_number(table[i, j], buf, pos, digits)
            if p < 0:
                python[i] = True
                break
            pos = p
        if python[i]:
            pos = start
            ends[i] = pos
            continue
        buf[pos] = 44
        pos += 1
        s = status[i]
        for c in range(label_len[s]):
            buf[pos] = labels[s, c]
            pos += 1
        buf[pos] = 44
        pos += 1
        if not open_row[i]:
            buf[pos] = 10
            pos += 1
        ends[i] = pos
    return pos


#: Bytes a row can take at most (9 numbers of at most 24 characters, a label, separators).
ROW_BYTES = 9 * 25 + 32


@kernel
def largest_sigma(cov, out):
    """sqrt(largest eigenvalue) of symmetric 3x3 matrices (n, 3, 3) (the trigonometric closed
    form of the eigenvalue; NaN in, NaN out)."""
    for n in range(cov.shape[0]):
        a = cov[n]
        p1 = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
        q = (a[0, 0] + a[1, 1] + a[2, 2]) / 3.0
        if not (math.isfinite(p1) and math.isfinite(q)):
            out[n] = math.nan
            continue
        if p1 == 0.0:
            out[n] = math.sqrt(max(0.0, max(a[0, 0], max(a[1, 1], a[2, 2]))))
            continue
        p2 = (a[0, 0] - q) ** 2 + (a[1, 1] - q) ** 2 + (a[2, 2] - q) ** 2 + 2.0 * p1
        p = math.sqrt(p2 / 6.0)
        b00, b11, b22 = (a[0, 0] - q) / p, (a[1, 1] - q) / p, (a[2, 2] - q) / p
        b01, b02, b12 = a[0, 1] / p, a[0, 2] / p, a[1, 2] / p
        r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
                   + b02 * (b01 * b12 - b11 * b02))
        r = min(1.0, max(-1.0, r))
        out[n] = math.sqrt(max(0.0, q + 2.0 * p * math.cos(math.acos(r) / 3.0)))
