"""The memory layout of the compiled step's matrices: rows that do not share the first-level cache's sets.

The compiled step (envs.kernel) keeps the ships' numbers as the rows of matrices, ships along a row
(a structure of arrays: its loops over ships run on contiguous numbers). A loop over the ships of a
span reads and writes many such rows at once; where the rows are a multiple of 4 kB apart, the same
ship of every row falls into the same set of the processor's first-level data cache, and that cache
holds only eight lines of a set. :func:`row_width` gives the rows a length that spreads them over the
sets (what that gained is measured in docs/results/benchmarks.md).
"""

from __future__ import annotations

__all__ = ["row_width"]


def row_width(n: int) -> int:
    """The length (in 8-byte numbers) to give the rows of a matrix of n ships' numbers, n or a little more.

    The rows of a matrix whose row is a multiple of 4 kB long (512 ships, 1024, 4096: the batch sizes RL
    users choose) put ship i of every row in the same set of the first-level data cache (32 kB in 8 ways
    of 64 sets of 64-byte lines on the x86 processors of the last decade: addresses 4 kB apart share a
    set), so a loop over ships that touches more than eight rows evicts its own lines at every ship, and
    its loads wait on stores 4 kB before them (the processor compares the addresses' low 12 bits only).
    A row of an odd number of 64-byte lines puts row k's ship i k lines further round the sets: n is
    rounded up to a multiple of 8, and by 8 more where the lines are even. Below 8 ships a row is less
    than a line and n is kept (a single environment's arrays keep their shape).

    Parameters
    ----------
    n : int
        Ships (columns in use), >= 0.

    Returns
    -------
    int
        The row's length, >= n; the columns from n on are never read.
    """
    if n < 8:
        return n
    lines = (n + 7) // 8
    return 8 * (lines + 1 - lines % 2)
