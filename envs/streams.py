"""The environments' random numbers: counter-based streams keyed by the seed, one per ship.

Every random number a ship's episode uses is a pure function of four integers, computed where it
is needed instead of read from a generator's state:

    block = Philox4x64-10(counter = (index, episode, purpose, part), key = seed)

Philox4x64-10 (Salmon, Moraes, Dror & Shaw 2011, "Parallel random numbers: as easy as 1, 2, 3",
SC'11) is the counter-based generator numpy ships as ``numpy.random.Philox``: a keyed bijection of
a 256-bit counter into four 64-bit words, ten rounds of multiply-and-xor. It passes the BigCrush
battery for any key, consecutive keys and counters included, so ships seeded s, s + 1, ... have
independent streams. It is written here in numba's subset (the kernel draws the readings'
normals inside its compiled loop), once, and compiled twice: with its 128-bit products as one
machine multiply (``philox``, a ship at a time) and as four products of 32-bit halves
(``philox_lanes``, for a loop over ships that LLVM vectorises: AVX2 has no 64 x 64 -> 128-bit
multiply but four 32 x 32 -> 64-bit ones an instruction); tests/envs/test_streams.py pins both to
numpy's Philox word for word.

The counter's words:

- ``purpose`` ``EPISODE`` (the draws at a reset: the scenario, the randomisation, the wave
  components, 4 uniforms a block, ``index`` the block) or ``READING`` (the sensors' noise,
  ``index`` the reading: 0 at the reset, k after the k-th step; ``part`` 0 and 1 give the eight
  words of which six are used);
- ``episode``: episodes since the ship was last seeded (0 after ``reset(seed=s)``, then one more
  at every reset without a seed, an autoreset included).

The key is the seed, an integer 0 <= s < 2**128 (its low and high 64-bit words). A vector
environment's sub-environment i is seeded s + i, so it draws exactly what a single environment
seeded s + i draws, episode by episode, whatever the batch's size and whichever ships reset
together. A ship never seeded is keyed by fresh entropy from the operating system
(``numpy.random.SeedSequence``).

Uniforms are numpy's doubles of a 64-bit word, (w >> 11) 2**-53 in [0, 1); standard normals come
in pairs by the Box-Muller transform (Box & Muller 1958) of two uniforms u, v:
sqrt(-2 ln(1 - u)) (cos 2 pi v, sin 2 pi v), in plain arithmetic that a loop over ships vectorises:
ln(1 - u) (1 - u is exact: u is a multiple of 2**-53) and the cosine and sine by envs.elementary,
within 1 ulp of libm's.

Why not one numpy Generator per ship: creating 65,536 Generators and reaching them from
compiled code (numba's typed lists) took seconds at a reset of a large batch; keys and counters
are two arrays.
"""

from __future__ import annotations

import math
from numbers import Integral

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from numpy.typing import NDArray

from . import compilation
from .config import NOISE_CHANNELS
from .elementary import log, sin_cos

_jit = compilation.njit(nogil=True, error_model="numpy")
_inline = compilation.njit(nogil=True, error_model="numpy", inline="always")

EPISODE = 0
"""Counter purpose of the draws at a reset."""
READING = 1
"""Counter purpose of the sensors' noise of a reading."""

SEED_LIMIT = 2**128
"""Seeds are integers 0 <= s < SEED_LIMIT (Philox's 128-bit key)."""

# Philox4x64's multipliers and Weyl increments (Salmon et al. 2011, Table 2; numpy's philox.h).
_M0 = np.uint64(0xD2E7470EE14C6C93)
_M1 = np.uint64(0xCA5A826395121157)
_W0 = np.uint64(0x9E3779B97F4A7C15)
_W1 = np.uint64(0xBB67AE8584CAA73B)
# numba types a mixed uint64 and int64 expression as float64: every constant is a uint64
_11 = np.uint64(11)
_EPISODE = np.uint64(EPISODE)
_READING = np.uint64(READING)
_ZERO = np.uint64(0)
_ONE = np.uint64(1)
_32 = np.uint64(32)
_LOW = np.uint64(0xFFFFFFFF)
_DOUBLE = 1.0 / 9007199254740992.0  # 2**-53
_52 = np.uint64(52)
_MANTISSA = np.uint64(2**52 - 1)
_EXPONENT_52 = np.uint64(0x4330000000000000)  # the exponent bits of 2**52
_TWO_52 = 4503599627370496.0
_TWO_PI = 2.0 * math.pi

if NOISE_CHANNELS != 6:
    raise ImportError("envs.streams.reading_normals draws six numbers a reading: follow NOISE_CHANNELS")


@intrinsic
def _mulhilo(typingctx, a, b):
    """The high and low 64-bit words of the 128-bit product a b of two uint64 (one machine multiply:
    LLVM's 128-bit integers, which numba's own arithmetic does not reach)."""
    signature = types.UniTuple(types.uint64, 2)(types.uint64, types.uint64)

    def codegen(context, builder, sig, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        high = builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))
        low = builder.trunc(product, ir.IntType(64))
        return context.make_tuple(builder, sig.return_type, (high, low))

    return signature, codegen


@_inline
def _mulhilo_halves(a, b):
    """The high and low 64-bit words of the 128-bit product a b of two uint64, from the four products of
    their 32-bit halves in 64-bit arithmetic (a = a1 2**32 + a0, ...; no sum overflows: a 64-bit product
    of two 32-bit halves plus a 32-bit number is below 2**64). A loop over ships that uses it
    vectorises: AVX2 multiplies four pairs of 32-bit numbers into 64 bits an instruction (vpmuludq),
    and has no 64 x 64 -> 128-bit multiply."""
    a0, a1, b0, b1 = a & _LOW, a >> _32, b & _LOW, b >> _32
    low = a0 * b0
    mid = a1 * b0 + (low >> _32)
    mid2 = a0 * b1 + (mid & _LOW)
    return a1 * b1 + (mid >> _32) + (mid2 >> _32), (mid2 << _32) | (low & _LOW)


def _round(s):
    """One round of Philox4x64 on s = (c0, c1, c2, c3, k0, k1), the counter and the round's key: the new
    counter and the next round's key (advanced by the Weyl increments)."""
    c0, c1, c2, c3, k0, k1 = s
    high0, low0 = _mulhilo(_M0, c0)
    high1, low1 = _mulhilo(_M1, c2)
    return high1 ^ c1 ^ k0, low1, high0 ^ c3 ^ k1, low0, k0 + _W0, k1 + _W1


def philox(c0, c1, c2, c3, k0, k1):
    """Philox4x64-10 of the counter (c0, c1, c2, c3) under the key (k0, k1), all uint64.

    Parameters
    ----------
    c0, c1, c2, c3 : numpy.uint64
        The counter's words, c0 the lowest.
    k0, k1 : numpy.uint64
        The key's words, k0 the lowest.

    Returns
    -------
    tuple of 4 numpy.uint64
        The block: what ``numpy.random.Philox(counter=c - 1, key=k).random_raw(4)`` returns
        (numpy advances the counter before it draws).
    """
    # the ten rounds written out: a loop of them is unrolled by LLVM only when the products are
    # single instructions, and a loop over ships vectorises only if nothing loops inside it
    s = _round((c0, c1, c2, c3, k0, k1))
    s = _round(s)
    s = _round(s)
    s = _round(s)
    s = _round(s)
    s = _round(s)
    s = _round(s)
    s = _round(s)
    s = _round(s)
    s = _round(s)
    return s[0], s[1], s[2], s[3]


_round_lanes = _inline(compilation.renamed(
    compilation.with_globals(_round, _mulhilo=_mulhilo_halves), "_lanes"))
philox_lanes = _inline(compilation.renamed(compilation.with_globals(philox, _round=_round_lanes), "_lanes"))
""":func:`philox` with the 128-bit products from 32-bit halves (the same formula, the same words), for a
loop over ships that LLVM vectorises (four 32 x 32 -> 64-bit products an AVX2 instruction)."""
_round = _inline(_round)
philox = _inline(philox)


@intrinsic
def _float_of_bits(typingctx, word):
    """The float64 whose 64 bits are those of the uint64 ``word`` (an LLVM bitcast)."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.uint64), codegen


@_inline
def uniform(word):
    """numpy's double in [0, 1) of a 64-bit word: its top 53 bits x times 2**-53.

    x is converted to a double through the float's bits, not by an integer conversion (AVX2 has no
    vector instruction for one, so a loop over ships would convert lane by lane): the double whose
    bits are 2**52's exponent and x's low 52 bits is 2**52 + (x mod 2**52), which is x when x's top
    bit (bit 52) is set and x + 2**52 when it is not. Both steps are exact: the same double as
    numpy's (x * 2**-53)."""
    x = word >> _11
    d = _float_of_bits(_EXPONENT_52 | (x & _MANTISSA))
    return (d if (x >> _52) != _ZERO else d - _TWO_52) * _DOUBLE


@_inline
def normal_pair(u, v):
    """Two independent standard normals from two uniforms in [0, 1) (Box-Muller)."""
    radius = math.sqrt(-2.0 * log(1.0 - u))
    s, c = sin_cos(_TWO_PI * v)
    return radius * c, radius * s


_FEW = 4  # ships: narrower spans are drawn ship by ship (reading_normals)


@_jit
def reading_normals(lo, hi, rows, keys, episodes, readings, out):
    """The next reading's six standard normals of ships rows[lo:hi] into rows lo..hi - 1 of ``out``
    (magnetometer x, y, z, inclinometer roll, pitch, rate gyro); their reading counts advance by one.

    Ship i's reading k has the uniforms of the blocks (k, episode, READING, 0) and (k, episode,
    READING, 1) of its stream, the first block's four words then the second's first two, and the
    normals of Box-Muller of the pairs (0, 1), (2, 3), (4, 5).

    Parameters
    ----------
    lo, hi : int
        The span of ``rows``.
    rows : (n,) int64 array
        The ships' indices.
    keys : (2, N) uint64 array
        The ships' keys (their seeds' low and high words).
    episodes, readings : (N,) uint64 arrays
        Episodes since each ship's seed, readings since its episode's reset (0 at the reset).
    out : (n, 6) float64 array
        Receives ship rows[j]'s normals in row j.
    """
    m = hi - lo
    if m < _FEW:  # the same numbers ship by ship, into ``out`` directly: the scratch rows below (two
        # allocations, ten rows' views, each view an atomic reference count) cost a single ship more than
        # its normals
        for j in range(lo, hi):
            i = rows[j]
            k0, k1, episode, reading = keys[0, i], keys[1, i], episodes[i], readings[i]
            readings[i] += _ONE
            a0, a1, a2, a3 = philox_lanes(reading, episode, _READING, _ZERO, k0, k1)
            b0, b1, _, _ = philox_lanes(reading, episode, _READING, _ONE, k0, k1)
            out[j, 0], out[j, 1] = normal_pair(uniform(a0), uniform(a1))
            out[j, 2], out[j, 3] = normal_pair(uniform(a2), uniform(a3))
            out[j, 4], out[j, 5] = normal_pair(uniform(b0), uniform(b1))
        return
    # the counters and keys as rows (a structure of arrays): the loop below runs over contiguous
    # numbers, which LLVM vectorises across ships; the gather through ``rows`` and the counts'
    # increments (a scatter) stay apart, in scalar code
    ships = np.empty((4, m), dtype=np.uint64)
    for t in range(m):
        i = rows[lo + t]
        ships[0, t], ships[1, t], ships[2, t], ships[3, t] = keys[0, i], keys[1, i], episodes[i], readings[i]
        readings[i] += _ONE
    k0, k1, episode, reading = ships[0], ships[1], ships[2], ships[3]
    z = np.empty((6, m))
    z0, z1, z2, z3, z4, z5 = z[0], z[1], z[2], z[3], z[4], z[5]
    for t in range(m):  # vectorised: Philox by 32-bit products, Box-Muller in arithmetic only
        a0, a1, a2, a3 = philox_lanes(reading[t], episode[t], _READING, _ZERO, k0[t], k1[t])
        b0, b1, _, _ = philox_lanes(reading[t], episode[t], _READING, _ONE, k0[t], k1[t])
        z0[t], z1[t] = normal_pair(uniform(a0), uniform(a1))
        z2[t], z3[t] = normal_pair(uniform(a2), uniform(a3))
        z4[t], z5[t] = normal_pair(uniform(b0), uniform(b1))
    for t in range(m):
        for c in range(6):
            out[lo + t, c] = z[c, t]


@_jit
def _episode_span(lo, hi, keys, episodes, rows, out):
    """:func:`episode_uniforms` of the ships rows[lo:hi] (into rows lo..hi - 1 of ``out``)."""
    count = out.shape[1]
    for j in range(lo, hi):
        i = rows[j]
        k0, k1, episode = keys[0, i], keys[1, i], episodes[i]
        for b in range((count + 3) // 4):
            block = philox(np.uint64(b), episode, _EPISODE, _ZERO, k0, k1)
            for q in range(min(4, count - 4 * b)):
                out[j, 4 * b + q] = uniform(block[q])


@_jit
def episode_uniforms(keys, episodes, rows, out):
    """The uniforms of the episodes starting now for the ships ``rows``.

    Parameters
    ----------
    keys : (2, N) uint64 array
        The ships' keys (low, high words).
    episodes : (N,) uint64 array
        Their episode counts.
    rows : (k,) int64 array
        The ships that reset.
    out : (k, count) float64 array
        Receives ship rows[j]'s first ``count`` uniforms of its episode in row j (block b holds
        uniforms 4 b to 4 b + 3).
    """
    _episode_span(0, rows.shape[0], keys, episodes, rows, out)


def _episode_chunks(chunks, keys, episodes, rows, out):
    """:func:`episode_uniforms` with the ships cut into ``chunks`` spans (one after the other, or on
    numba's threads in the parallel build: each ship's numbers are its own, the same either way)."""
    n = rows.shape[0]
    for c in numba.prange(chunks):
        _episode_span(c * n // chunks, (c + 1) * n // chunks, keys, episodes, rows, out)


episode_uniforms_chunks = _jit(_episode_chunks)
"""Compiled serial driver of :func:`episode_uniforms` over spans: ``(chunks, keys, episodes, rows, out)``."""
episode_uniforms_parallel = compilation.njit(nogil=True, error_model="numpy", parallel=True)(
    compilation.renamed(_episode_chunks, "_parallel"))
"""The same on numba's threads (envs.threads chooses between the two)."""


def check_seed(name: str, seed: object) -> int:
    """``seed`` as a Python int, refused unless an integer 0 <= seed < 2**128.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    seed : object
        The value to check.

    Returns
    -------
    int
        The seed.

    Raises
    ------
    TypeError
        If ``seed`` is not an integer (bool included).
    ValueError
        If it is negative or not below 2**128.
    """
    if isinstance(seed, bool) or not isinstance(seed, Integral):
        raise TypeError(f"{name} must be None or an integer, got {type(seed).__name__} {seed!r}")
    s = int(seed)
    if not 0 <= s < SEED_LIMIT:
        raise ValueError(f"{name} must be an integer from 0 to 2**128 - 1, got {s}")
    return s


def fresh_seed() -> int:
    """A seed of 128 bits of the operating system's entropy (numpy.random.SeedSequence)."""
    return int(np.random.SeedSequence().entropy) % SEED_LIMIT


def consecutive_keys(first: int, indices: NDArray[np.integer]) -> NDArray[np.uint64]:
    """The keys of the seeds first + i for the ship indices ``indices``, modulo 2**128.

    Parameters
    ----------
    first : int
        A seed, 0 <= first < 2**128.
    indices : (k,) integer array
        Non-negative offsets.

    Returns
    -------
    (2, k) uint64 array
        The low and high words of each seed.
    """
    offsets = np.asarray(indices, dtype=np.uint64)
    low0 = np.uint64(first & 0xFFFFFFFFFFFFFFFF)
    high0 = np.uint64(first >> 64)
    low = low0 + offsets  # wraps modulo 2**64
    high = high0 + (low < low0).astype(np.uint64)  # the carry (wraps at 2**128)
    return np.stack((low, high))
