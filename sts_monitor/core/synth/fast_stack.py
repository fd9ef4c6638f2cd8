"""``stack_last``: ``np.stack(arrays, axis=-1)`` for same-shaped arrays without numpy's dispatch overhead.

The per-step simulation and the optimiser's cost evaluate the model on small arrays (a batch of trials,
one time step), where ``np.stack``'s argument handling costs more than the arithmetic; filling a
preallocated array is several times cheaper there and identical in result.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def stack_last(*arrays: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """The arrays as the last axis of a new float array; the shape is that of the array with the most
    dimensions (the others must broadcast to it, e.g. scalars)."""
    shape: tuple[int, ...] = ()
    for a in arrays:
        sh = getattr(a, "shape", ())
        if len(sh) > len(shape):
            shape = sh
    out = np.empty(shape + (len(arrays),))
    for i, a in enumerate(arrays):
        out[..., i] = a
    return out
