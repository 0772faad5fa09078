"""A small least-recently-used cache keyed by the exact bytes of arrays.

python-control's ``interconnect`` evaluates a static block several times per
time step and declares an algebraic loop unless consecutive passes return
bit-identical outputs, so an SDRE block must answer the same inputs with the
same array, without solving again.  Keys are ``ndarray.tobytes()`` of the
inputs: two inputs share an entry only if every bit agrees.
"""

from collections import OrderedDict
from typing import Any

import numpy as np

__all__ = ["ExactCache", "exact_key"]


def exact_key(*arrays: Any) -> bytes:
    """Bytes that identify float arrays bit for bit (shape included).

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.cache import exact_key
    >>> exact_key(np.array([0.1, 0.2])) == exact_key(np.array([0.1, 0.2]))
    True
    >>> exact_key(np.array([0.0])) == exact_key(np.array([-0.0]))
    False
    """
    parts = []
    for a in arrays:
        a = np.asarray(a, dtype=float)
        parts.append(len(a.shape).to_bytes(1, "little"))
        parts.append(np.asarray(a.shape, dtype=np.int64).tobytes())
        parts.append(a.tobytes())
    return b"".join(parts)


class ExactCache:
    """Least-recently-used mapping with at most `size` entries.

    Examples
    --------
    >>> from sdrectl.cache import ExactCache
    >>> c = ExactCache(2)
    >>> c.put(b'a', 1); c.put(b'b', 2); c.put(b'c', 3)
    >>> c.get(b'a') is None, c.get(b'c'), len(c)
    (True, 3, 2)
    """

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self._data: OrderedDict[Any, Any] = OrderedDict()

    def get(self, key: Any) -> Any:
        """The value stored under `key` (now the most recent), or None."""
        value = self._data.get(key)
        if value is not None:
            self._data.move_to_end(key)
        return value

    def put(self, key: Any, value: Any) -> None:
        """Store `value`, dropping the least recently used entry if full."""
        self._data[key] = value
        self._data.move_to_end(key)
        if len(self._data) > self.size:
            self._data.popitem(last=False)

    def clear(self) -> None:
        """Forget every entry."""
        self._data.clear()

    def __len__(self) -> int:
        return len(self._data)
