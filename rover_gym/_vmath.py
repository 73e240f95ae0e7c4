"""Elementary functions the compiled physics can vectorise (numba; private).

LLVM cannot vectorise a loop that calls the C library's ``atan``, ``exp``, ``expm1``,
``tanh``, ``sin`` or ``cos`` (numba's pip wheels have no vector math library), and the first
four are a large part of a wheel-force evaluation. These are the
Cephes Math Library algorithms (S. L. Moshier, netlib.org/cephes: atan.c, exp.c, unity.c,
tanh.c, sin.c), written without calls and with their branches as selects, so that a loop
over rovers compiles to SIMD code. Accuracy against numpy is tested in
``tests/test_vmath.py`` (within twice the double epsilon over the ranges the physics uses;
NaN and infinities propagate as in numpy; exp flushes subnormal results to 0). ``sign`` and
``clip`` are numpy's ``np.sign`` and ``np.minimum(np.maximum(x, lo), hi)`` for scalars.

With ``NUMBA_DISABLE_JIT=1`` everything here runs as plain Python (the bit pattern move of
``exp`` goes through :mod:`struct`), so the whole compiled env step can be stepped through
in a debugger.
"""

from __future__ import annotations

import math
import struct

import numba
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["atan", "exp", "expm1", "sincos", "tanh", "sign", "clip", "at"]


def _python_float_from_bits(bits):
    """The float64 whose IEEE-754 bit pattern is the int64 ``bits``."""
    return struct.unpack("<d", struct.pack("<q", bits))[0]


# the interpreter's stand-ins for the intrinsics (rover_gym._jit.interpreted)
__python_twins__ = {"_float_from_bits": _python_float_from_bits}

if numba.config.DISABLE_JIT:
    _float_from_bits = _python_float_from_bits
else:

    @intrinsic
    def _float_from_bits(typingctx, bits):
        """The float64 whose IEEE-754 bit pattern is the int64 ``bits`` (a register move)."""
        sig = types.float64(types.int64)

        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], ir.DoubleType())

        return sig, codegen


@njit(cache=True, error_model="numpy", inline="always")
def sign(x):
    """np.sign of a scalar: 1.0, -1.0, or x itself for 0 and NaN."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x


@njit(cache=True, error_model="numpy", inline="always")
def at(a, i):
    """Element i of a 1-D array of the loop's size, or its only element (a broadcast
    argument of size 1, see :func:`rover_gym._jit.flat_broadcast`)."""
    return a[i] if a.shape[0] > 1 else a[0]


@njit(cache=True, error_model="numpy", inline="always")
def clip(x, lo, hi):
    """np.minimum(np.maximum(x, lo), hi) of scalars, NaN-propagating like numpy (Python's
    max and min keep their first argument unless another compares greater or smaller,
    so a NaN x stays NaN; numba lowers them to selects, without branches)."""
    return min(max(x, lo), hi)


# exp.c: exp(x) = 2^n exp(r), |r| <= ln2 / 2, exp(r) = 1 + 2 r P(r^2) / (Q(r^2) - r P(r^2))
_LOG2E = 1.4426950408889634073599
_LN2_HI = 6.93145751953125e-1  # ln 2 in two parts (Cody-Waite): n * _LN2_HI is exact
_LN2_LO = 1.42860682030941723212e-6
_EP0, _EP1, _EP2 = 1.26177193074810590878e-4, 3.02994407707441961300e-2, 9.99999999999999999910e-1
_EQ0, _EQ1, _EQ2, _EQ3 = (
    3.00198505138664455042e-6,
    2.52448340349684104192e-3,
    2.27265548208155028766e-1,
    2.00000000000000000009e0,
)
# below ln(2^-1022) the result would be subnormal: it is flushed to 0, because arithmetic on
# subnormal floats takes a microcode assist (~100 cycles) and a vector of rovers runs at the
# speed of its slowest lane; above 709.8, exp overflows to inf
_EXP_LO, _EXP_HI = -708.39, 709.8


@njit(cache=True, error_model="numpy", inline="always")
def _exp_pade(r):
    """exp(r) - 1 for |r| <= 0.5 (the rational form shared by exp.c and unity.c)."""
    rr = r * r
    p = r * ((_EP0 * rr + _EP1) * rr + _EP2)
    return 2.0 * (p / ((((_EQ0 * rr + _EQ1) * rr + _EQ2) * rr + _EQ3) - p))


@njit(cache=True, error_model="numpy", inline="always")
def exp(x):
    """e**x (Cephes exp.c); 0 below -708.39 (where e**x is subnormal), inf above 709.8,
    NaN for NaN."""
    # the limits first: max keeps its first argument unless x compares greater, so a NaN x
    # gives a finite xc (the result is x itself, below), and int() below never sees NaN
    xc = min(max(_EXP_LO, x), _EXP_HI)
    t = _LOG2E * xc + 0.5
    k = int(t)  # n = floor(t), without the libm call that would stop vectorisation
    k = k - 1 if k > t else k
    n = float(k)
    r = xc - n * _LN2_HI - n * _LN2_LO
    e = 1.0 + _exp_pade(r)
    # 2^n in two factors so that each is a normal float (n goes from -1022 to 1024)
    k1 = k >> 1
    e = e * _float_from_bits((k1 + 1023) << 52) * _float_from_bits((k - k1 + 1023) << 52)
    e = 0.0 if x < _EXP_LO else e
    return x if x != x else e


@njit(cache=True, error_model="numpy", inline="always")
def expm1(x):
    """e**x - 1 (Cephes unity.c): the rational form for |x| <= 0.5, exp(x) - 1 beyond;
    x itself below 1e-17 (where e**x - 1 rounds to x and the rational form underflows)."""
    a = abs(x)
    small = x if a < 1e-17 else _exp_pade(x)
    return small if a <= 0.5 else exp(x) - 1.0


# atan.c: range reduction to |x| <= 0.66, atan(x) = x + x z P(z) / Q(z), z = x^2
_T3P8 = 2.41421356237309504880  # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)
_AP0, _AP1, _AP2, _AP3, _AP4 = (
    -8.750608600031904122785e-1,
    -1.615753718733365076637e1,
    -7.500855792314704667340e1,
    -1.228866684490136173410e2,
    -6.485021904942025371773e1,
)
_AQ0, _AQ1, _AQ2, _AQ3, _AQ4 = (
    2.485846490142306297962e1,
    1.650270098316988542046e2,
    4.328810604912902668951e2,
    4.853903996359136964868e2,
    1.945506571482613964425e2,
)


@njit(cache=True, error_model="numpy", inline="always")
def atan(x):
    """Arc tangent in (-pi/2, pi/2) (Cephes atan.c), sign of zero kept."""
    a = abs(x)
    big = a > _T3P8
    mid = a > 0.66
    t = -1.0 / a if big else ((a - 1.0) / (a + 1.0) if mid else a)
    base = math.pi / 2 if big else (math.pi / 4 if mid else 0.0)
    extra = _MOREBITS if big else (0.5 * _MOREBITS if mid else 0.0)
    z = t * t
    p = (((_AP0 * z + _AP1) * z + _AP2) * z + _AP3) * z + _AP4
    q = ((((z + _AQ0) * z + _AQ1) * z + _AQ2) * z + _AQ3) * z + _AQ4
    y = base + ((t * (z * p / q) + t) + extra)
    return math.copysign(y, x)


# tanh.c: x + x^3 P(x^2) / Q(x^2) for |x| < 0.625, 1 - 2 / (e^(2|x|) + 1) beyond
_TP0, _TP1, _TP2 = -9.64399179425052238628e-1, -9.92877231001918586564e1, -1.61468768441708447952e3
_TQ0, _TQ1, _TQ2 = 1.12811678491632931402e2, 2.23548839060100448583e3, 4.84406305325125486048e3


@njit(cache=True, error_model="numpy", inline="always")
def tanh(x):
    """Hyperbolic tangent (Cephes tanh.c); +-1 for large |x|, NaN for NaN."""
    a = abs(x)
    s = x * x
    ratio = ((_TP0 * s + _TP1) * s + _TP2) / (((s + _TQ0) * s + _TQ1) * s + _TQ2)
    small = math.copysign(a + a * s * ratio, x)
    large = math.copysign(1.0 - 2.0 / (exp(2.0 * a) + 1.0), x)
    return small if a < 0.625 else large


# sin.c: reduction by multiples of pi/4 (pi/4 in three parts, Cody-Waite), then the sine or
# cosine polynomial on |z| <= pi/4; accurate for |x| up to about 1e9 (rover headings)
_DP1, _DP2, _DP3 = 7.85398125648498535156e-1, 3.77489470793079817668e-8, 2.69515142907905952645e-15
_S0, _S1, _S2, _S3, _S4, _S5 = (
    1.58962301576546568060e-10,
    -2.50507477628578072866e-8,
    2.75573136213857245213e-6,
    -1.98412698295895385996e-4,
    8.33333333332211858878e-3,
    -1.66666666666666307295e-1,
)
_C0, _C1, _C2, _C3, _C4, _C5 = (
    -1.13585365213876817300e-11,
    2.08757008419747316778e-9,
    -2.75573141792967388112e-7,
    2.48015872888517045348e-5,
    -1.38888888888730564116e-3,
    4.16666666666665929218e-2,
)


@njit(cache=True, error_model="numpy", inline="always")
def sincos(x):
    """(sin x, cos x) (Cephes sin.c, both from one range reduction); NaN for inf or NaN."""
    a = abs(x)
    finite = a <= 1e15  # False for inf and NaN
    k = int(a / (math.pi / 4)) if finite else 0
    k = k + (k & 1)  # the nearest even multiple: |z| <= pi/4
    j = k & 7
    y = float(k)
    z = ((a - y * _DP1) - y * _DP2) - y * _DP3
    zz = z * z
    s = z + z * (zz * (((((_S0 * zz + _S1) * zz + _S2) * zz + _S3) * zz + _S4) * zz + _S5))
    c = (
        1.0
        - 0.5 * zz
        + zz * zz * (((((_C0 * zz + _C1) * zz + _C2) * zz + _C3) * zz + _C4) * zz + _C5)
    )
    swap = j == 2 or j == 6
    sin_a = c if swap else s
    cos_a = s if swap else c
    sin_a = -sin_a if j >= 4 else sin_a
    cos_a = -cos_a if (j == 2 or j == 4) else cos_a
    nan = x - x  # NaN for inf and NaN
    return (math.copysign(1.0, x) * sin_a if finite else nan), (cos_a if finite else nan)
