"""Compiled helpers of the stream's hot path: CSV rows of numbers, and the largest eigenvalue
of 3x3 covariances.

Number format: C's ``%.16g`` exactly (16 significant digits, correctly rounded, trailing zeros
dropped, fixed notation for decimal exponents -4..15, else ``d.ddde-XX``), NaN as an empty
cell. The digits are ``round(|x| 10^k)``: for an exact power of ten ``10^k`` (k <= 22, |x| >=
1e-7) computed exactly with Dekker's two-product; for 22 < k <= 44 (1e-28 <= |x| < 1e-7) as
``(x 1e22) 10^(k-22)``, exact but for a term of a relative 1e-32, which can change a digit only
when the exact product lies within about 2e-16 of a rounding tie (no product is a tie there).
Numbers outside 1e-28 <= |x| < 1e15 (or infinite) are left to Python: their row is flagged.

Bulk tables (:mod:`spmkin.stream.csvio`): :func:`table_rows` writes rows of numbers as
``%.12f`` trimmed, ``%.16g``, integers and labels; :func:`parse_table` reads the numbers of
CSV rows exactly (Clinger's fast path, and :func:`_long_quotient` for 16 to 18 digits).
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


#: the exact powers of ten 10**0 .. 10**22 (a table: no pow() per number)
_POW10 = np.array([float(10**k) for k in range(23)])


@inline_kernel
def _scaled(a, k):
    """p + err == a * 10**k: exactly for k <= 22 (10**k exact), and for 22 < k <= 44 up to
    a relative 1e-32 (a * 1e22 exactly, then times the exact 10**(k - 22))."""
    if k <= 22:
        return _two_product(a, _POW10[k])
    p1, e1 = _two_product(a, 1e22)
    scale = _POW10[k - 22]
    p, err = _two_product(p1, scale)
    return p, err + e1 * scale


@inline_kernel
def _round_scaled(a, k):
    """round-half-even(a * 10**k) for 0 <= k <= 44 (see :func:`_scaled`; for k > 22 no
    product is a tie, so the 1e-32 cannot change a rounding)."""
    p, err = _scaled(a, k)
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
        if frac < -1.5:  # (only for k > 22: err then reaches 2)
            mi -= 1
    elif frac == -0.5:
        mi -= mi & 1
    return mi


_LOW = 1_000_000_000_000_000  # 1e15: 16 digits
_HIGH = 10_000_000_000_000_000


@inline_kernel
def _below(a, k):
    """a * 10**k < 1e15 (exactly for k <= 22)."""
    p, err = _scaled(a, k)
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
    if not (1e-28 <= a < 1e15):
        return -1
    # floor(log10(a)) from the binary exponent (at most one too low), then one comparison
    # with a power of ten (inexact below 1: the loop below is the exact judge either way)
    e = int(math.floor((math.frexp(a)[1] - 1) * 0.30102999566398120))
    if e >= -1:
        if a >= _POW10[e + 1]:
            e += 1
    elif e >= -23 and a * _POW10[-e - 1] >= 1.0:
        e += 1
    m = np.int64(0)
    for _ in range(3):  # log10 may be one off near a power of ten
        k = 15 - e
        if k < 0 or k > 44:
            return -1
        m = _round_scaled(a, k)
        if m >= _HIGH:
            e += 1
        elif m < _LOW:
            e -= 1
        else:
            if m == _LOW and k < 44 and _below(a, k):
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


# ------------------------------------------------------------------ bulk CSV tables
#: column kinds of :func:`table_rows`
FIXED12, INTEGER, LABEL, G16 = 0, 1, 2, 3
#: below this magnitude a float's 12-decimal digits fit a double's integer range exactly
_FIXED_BELOW = 9000.0


#: the ASCII digits of 00 .. 99, two bytes each
_PAIRS = np.array([
    48 + (k // 10 if j == 0 else k % 10) for k in range(100) for j in range(2)], dtype=np.uint8)


@inline_kernel
def _write_fixed12(x, buf, pos):
    """Write x as ``f"{x:.12f}"`` with trailing zeros (and a trailing point) dropped, and 0
    for a zero of either sign; NaN is an empty cell. Returns the new position, or -1 when
    Python must format it (|x| >= 9000, or infinite)."""
    if x != x:
        return pos
    if x == 0.0:
        buf[pos] = _ZERO
        return pos + 1
    a = abs(x)
    if not a < _FIXED_BELOW:
        return -1
    # round-half-even(a * 1e12) on the exact product (Dekker), as %.12f rounds
    p, err = _two_product(a, 1e12)
    r = np.rint(p)
    f = p - r
    m = np.int64(r)
    if f == 0.5 and err > 0.0:
        m += 1
    elif f == -0.5 and err < 0.0:
        m -= 1
    if x < 0:
        buf[pos] = 45
        pos += 1
    ip = m // 1_000_000_000_000
    fp = m - ip * 1_000_000_000_000
    if ip >= 1000:
        buf[pos] = _ZERO + ip // 1000
        pos += 1
    if ip >= 100:
        buf[pos] = _ZERO + (ip // 100) % 10
        pos += 1
    if ip >= 10:
        buf[pos] = _ZERO + (ip // 10) % 10
        pos += 1
    buf[pos] = _ZERO + ip % 10
    pos += 1
    if fp:
        buf[pos] = 46
        pos += 1
        for k in range(10, -1, -2):  # two digits at a time
            q = fp // 100
            d = fp - q * 100
            buf[pos + k] = _PAIRS[2 * d]
            buf[pos + k + 1] = _PAIRS[2 * d + 1]
            fp = q
        last = pos + 11
        while buf[last] == _ZERO:
            last -= 1
        pos = last + 1
    return pos


@kernel
def table_rows(table, kinds, labels, label_len, buf, ends, python):
    """CSV rows of ``table`` (n, c): column j is written by its kind ``kinds[j]``:
    :data:`FIXED12` (``%.12f`` without trailing zeros, NaN empty), :data:`INTEGER` (a
    non-negative integer; negative: empty), :data:`LABEL` (``labels[int(value)]``, of length
    ``label_len``), :data:`G16` (``%.16g``, NaN empty). ``ends[i]`` is where row i ends in
    ``buf``; ``python[i]`` is set when row i holds a number Python must format (the row is
    then left out). Returns the bytes used."""
    pos = 0
    digits = np.empty(20, np.int64)
    for i in range(table.shape[0]):
        start = pos
        python[i] = False
        for j in range(table.shape[1]):
            if j:
                buf[pos] = 44
                pos += 1
            x = table[i, j]
            kind = kinds[j]
            if kind == 0:
                p = _write_fixed12(x, buf, pos)
            elif kind == 1:
                p = pos
                if x >= 0:
                    v = np.int64(x)
                    nd = 0
                    while True:
                        digits[nd] = v % 10
                        v //= 10
                        nd += 1
                        if v == 0:
                            break
                    for k in range(nd - 1, -1, -1):
                        buf[p] = _ZERO + digits[k]
                        p += 1
            elif kind == 2:
                s = np.int64(x)
                p = pos
                for c in range(label_len[s]):
                    buf[p] = labels[s, c]
                    p += 1
            else:
                p = _write_number(x, buf, pos, digits)
            if p < 0:
                python[i] = True
                break
            pos = p
        if python[i]:
            pos = start
        else:
            buf[pos] = 10
            pos += 1
        ends[i] = pos
    return pos


@inline_kernel
def _long_quotient(m, k):
    """The double nearest ``m / 10**k`` (ties to even) for an integer ``2**53 <= m < 10**18``
    and ``1 <= k <= 22`` (16 to 18 significant digits, e.g. Python's 17-digit ``repr``), or
    NaN where this cannot decide (Python's ``float`` reads that cell).

    ``q = fl(fl(m) / 10**k)`` is within 1.01 ulp of the exact quotient ``x``, so the answer is
    ``q`` or a neighbour: ``t = (m - q 10**k) / (10**k ulp(q))`` (the exact remainder: ``q
    10**k`` by Dekker's two-product, ``m = fl(m) + (m - fl(m))`` exactly, the difference
    ``fl(m) - hi`` exact by Sterbenz) is ``(x - q) / ulp(q)`` up to an absolute 1e-15, and
    ``q +- ulp`` is nearer than ``q`` when ``|t| > 1/2``. Undecided (NaN): ``|t|`` within 1e-6
    of 1/2 (a tie or near one), ``q`` a power of two (the ulp below it is half the one
    above)."""
    p = _POW10[k]
    mh = float(m)
    ml = float(m - np.int64(mh))  # exact: |m - fl(m)| <= 64
    q = mh / p
    hi, lo = _two_product(q, p)
    r = ((mh - hi) - lo) + ml
    f, e = math.frexp(q)
    if f == 0.5:
        return math.nan
    ulp = math.ldexp(1.0, e - 53)
    t = r / (p * ulp)
    a = abs(t)
    if abs(a - 0.5) < 1e-6 or not a < 1.5:
        return math.nan
    if t > 0.5:
        return q + ulp
    if t < -0.5:
        return q - ulp
    return q


@inline_kernel
def _is_digit(c):
    return 48 <= c <= 57


@kernel
def parse_table(data, n_fields, wanted, status_col, status_labels, status_len, ok_code,
                values, codes, hard):
    """Parse the rows of ``data`` (uint8: the CSV body after the header, ASCII, one row per
    ``\\n``, an optional ``\\r`` before it): ``n_fields`` comma-separated fields a row;
    ``values[i, k]`` the number in field ``wanted[k]`` of row i; ``codes[i]`` the index in
    ``status_labels`` of field ``status_col`` (when >= 0; a row whose status is not
    ``ok_code`` gets NaN values and its cells are not read). A number is
    ``[+-]digits[.digits][(e|E)[+-]digits]``, read exactly (at most 18 significant digits,
    ``m * 10**e`` with ``|e| <= 22``: Clinger's fast path for ``m < 2**53``, else for
    ``e < 0`` :func:`_long_quotient`); any other number (or one :func:`_long_quotient`
    cannot decide) is NaN with ``hard[i, k]`` set (Python reads it). Returns
    the row count, or ``-(line + 1)`` for the first data line (0-based) with anything else
    (an empty or odd cell, a quote, a blank line, another field count, an unknown status):
    the caller's row reader then gives its exact message."""
    n = 0
    pos = 0
    size = data.shape[0]
    nw = wanted.shape[0]
    field_of = np.full(n_fields, -1, np.int64)
    for k in range(nw):
        field_of[wanted[k]] = k
    while pos < size:
        if n >= values.shape[0]:
            return -(n + 1)
        # the status first (it decides whether the numbers are read)
        code = ok_code
        end = pos
        while end < size and data[end] != 10:
            end += 1
        stop = end
        if stop > pos and data[stop - 1] == 13:
            stop -= 1
        if status_col >= 0:
            f = 0
            a = pos
            while f < status_col and a < stop:
                if data[a] == 44:
                    f += 1
                a += 1
            b = a
            while b < stop and data[b] != 44:
                b += 1
            code = -1
            for s in range(status_labels.shape[0]):
                if status_len[s] == b - a:
                    same = True
                    for c in range(b - a):
                        if data[a + c] != status_labels[s, c]:
                            same = False
                            break
                    if same:
                        code = s
                        break
            if code < 0:
                return -(n + 1)
        codes[n] = code
        f = 0
        a = pos
        while True:
            b = a
            while b < stop and data[b] != 44:
                b += 1
            k = field_of[f] if f < n_fields else -1
            if f >= n_fields:
                return -(n + 1)
            if k >= 0:
                if code != ok_code:
                    values[n, k] = math.nan
                else:
                    # [+-]digits[.digits][(e|E)[+-]digits]
                    c = a
                    neg = False
                    if c < b and (data[c] == 43 or data[c] == 45):
                        neg = data[c] == 45
                        c += 1
                    m = np.int64(0)
                    nd = 0  # significant digits kept in m (at most 18: m < 2**63)
                    dropped = False  # a non-zero digit beyond them
                    scale = 0  # the value is m * 10**scale
                    seen = 0
                    while c < b and _is_digit(data[c]):
                        seen += 1
                        d = data[c] - 48
                        if nd < 18:
                            if m or d:
                                m = m * 10 + d
                                nd += 1
                        else:
                            scale += 1
                            dropped = dropped or d != 0
                        c += 1
                    if c < b and data[c] == 46:
                        c += 1
                        while c < b and _is_digit(data[c]):
                            seen += 1
                            d = data[c] - 48
                            if nd < 18:
                                if m or d:
                                    m = m * 10 + d
                                    nd += 1
                                scale -= 1
                            else:
                                dropped = dropped or d != 0
                            c += 1
                    if seen == 0:
                        return -(n + 1)
                    if c < b and (data[c] == 101 or data[c] == 69):
                        c += 1
                        eneg = False
                        if c < b and (data[c] == 43 or data[c] == 45):
                            eneg = data[c] == 45
                            c += 1
                        if not (c < b and _is_digit(data[c])):
                            return -(n + 1)
                        ex = 0
                        while c < b and _is_digit(data[c]):
                            if ex < 100000:
                                ex = ex * 10 + (data[c] - 48)
                            c += 1
                        scale += -ex if eneg else ex
                    if c != b:
                        return -(n + 1)
                    if m == 0 and not dropped:
                        v = 0.0
                    elif dropped or scale > 22 or scale < -22:
                        v = math.nan
                    elif m < 9007199254740992:
                        if scale >= 0:
                            v = float(m) * _POW10[scale]
                        else:
                            v = float(m) / _POW10[-scale]
                    elif scale < 0:
                        v = _long_quotient(m, -scale)
                    else:
                        v = math.nan
                    if v != v:
                        hard[n, k] = True
                    values[n, k] = -v if neg else v
            f += 1
            if b >= stop:
                break
            a = b + 1
        if f != n_fields:
            return -(n + 1)
        n += 1
        pos = end + 1
    return n
