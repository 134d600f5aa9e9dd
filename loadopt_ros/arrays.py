"""The array types of the core's annotations (one place; float64 throughout).

``Vector`` and ``Matrix`` are the same numpy type, ``NDArray[np.float64]``: the two names say which
shape a signature means (1-D, 2-D or more). ``ArrayLike`` is what a public input accepts (a list, a
tuple or an array), converted by the function; ``Floats`` and ``Rows`` what a function iterates
over as it is (a vector or a list of numbers; a matrix or a list of vectors).
"""

from typing import Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Mask = NDArray[np.bool_]
Floats = Union[Vector, Sequence[float]]  # a vector or a list of numbers
Rows = Union[Matrix, Sequence[Vector]]  # a matrix or a list of vectors (its rows)

__all__ = ["ArrayLike", "Floats", "Mask", "Matrix", "NDArray", "Rows", "Vector"]
