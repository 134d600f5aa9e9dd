"""The array types of the core's annotations (one place; float64 throughout).

``Vector`` and ``Matrix`` are the same numpy type, ``NDArray[np.float64]``: the two names say which
shape a signature means (1-D, 2-D or more). ``ArrayLike`` is what a public input accepts (a list, a
tuple or an array), converted by the function.
"""

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Mask = NDArray[np.bool_]

__all__ = ["ArrayLike", "Mask", "Matrix", "NDArray", "Vector"]
