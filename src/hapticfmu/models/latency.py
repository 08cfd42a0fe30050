"""Random latencies for the ZOH/DAC's jitter: splitmix64 as a counter, in pure Python.

splitmix64 (Steele, Lea and Flood, 2014; Vigna's reference C) is a generator whose n-th output
is a fixed mix of ``seed + (n + 1) * GAMMA``: its whole state is the seed and the number of
draws taken, two integers a model's STATE saves as they are (no 64-bit word that the state's
signed int64 could not hold). No numpy: it runs inside the FMUs, on CPython 3.9.

Two laws of the extra latency j (in samples) of each command:

- ``UNIFORM``: j uniform over 0..J, exact (rejection of the top of the 2^64 range, never the
  modulo's bias);
- ``TWO_POINT``: j = J with probability ``late``, else 0: a controller that meets its slot or
  is pre-empted by one task of fixed length (an occasional overrun, late = 0.01), and for a
  given range the law of largest variance.
"""

from __future__ import annotations

MASK = (1 << 64) - 1
GAMMA = 0x9E3779B97F4A7C15
UNIFORM, TWO_POINT = 0, 1
LAWS = {UNIFORM: "uniform", TWO_POINT: "two-point"}


def splitmix64(seed: int, n: int) -> int:
    """The n-th output (n = 0, 1, ...) of splitmix64 seeded with ``seed``, in [0, 2^64)."""
    z = (seed + (n + 1) * GAMMA) & MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def below(bound: int, seed: int, n: int) -> tuple[int, int]:
    """A uniform integer in 0..bound-1 from draw n on, and the next draw's index."""
    limit = (1 << 64) - (1 << 64) % bound  # the largest multiple of bound: no bias
    z = splitmix64(seed, n)
    while z >= limit:
        n += 1
        z = splitmix64(seed, n)
    return z % bound, n + 1


def extra_latency(law: int, most: int, late: float, seed: int, n: int) -> tuple[int, int]:
    """The extra latency [samples] of one command under ``law`` (at most ``most``), from
    draw n on, and the next draw's index."""
    if law == TWO_POINT:
        unit = (splitmix64(seed, n) >> 11) * 2.0**-53  # in [0, 1), 53 bits
        return (most if unit < late else 0), n + 1
    return below(most + 1, seed, n)
