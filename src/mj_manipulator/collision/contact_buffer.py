"""A fixed numpy view of an MjData's contact array, for "is any contact a collision?" tests.

``data.contact`` builds a new wrapper and new field arrays on every access (about 1 µs
each), and numpy's ``any`` is a ufunc reduction (about 2 µs). This view is made once per
MjData: MuJoCo keeps the contacts at the start of the data's arena (``mj_collision``
resets the arena pointer to ``ncon * sizeof(mjContact)``), so one structured array over
that memory serves every later call, sliced to ``ncon``.

Each row's geom pair is read as one little-endian int64, ``key = a + b·2³²`` with
``(a, b)`` the two geom ids (``geom2, geom[0]`` where the struct still carries the
``geom1``/``geom2`` copies in front of ``geom[2]``, which keeps the read 8-byte aligned;
else ``geom[0], geom[1]``). With ``M >= ngeom`` and ``P = 2³² - M``, ``2³² ≡ M (mod P)``,
so ``key % P`` is exactly ``a + b·M`` (it is below ``M² <= P``): one remainder gives the
index of the pair in a flat ``(M, M)`` table of thresholds, which must be symmetric.

The first contact is tested on its own before the rest: MuJoCo lists contacts by body
pair, world (floor) pairs first, and for a colliding arm the first contact is usually a
collision (200 of 200 colliding Panda configurations, with and without a cluttered table).
"""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np

#: Largest geom count for which the pair key fits (M² must stay below 2³² - M).
MAX_KEY_GEOMS = 32768


class ContactBuffer:
    """Structured view of the contacts of one MjData (``dist`` and the geom-pair key).

    Built lazily from the first ``mj_collision`` result with at least two contacts (the
    row size is read from the field strides). :meth:`any_below` answers whether some
    contact is closer than its pair's threshold, in eight numpy calls at most.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if model.ngeom > MAX_KEY_GEOMS:
            raise ValueError(f"at most {MAX_KEY_GEOMS} geoms, got {model.ngeom}")
        self.data = data
        self.width = int(model.ngeom)
        self.modulus = np.int64(2**32 - self.width)
        self._modulus = 2**32 - self.width
        self._view: np.ndarray | None = None
        self._dist = self._key = np.zeros(0)
        self._address = 0
        self._first: tuple[ctypes.c_double, ctypes.c_int64] | None = None

    def _bind(self) -> np.ndarray | None:
        """The structured view over the arena, or None while fewer than 2 contacts exist."""
        con = self.data.contact
        dist, geom = con.dist, con.geom
        if dist.shape[0] < 2:
            return None
        address = dist.__array_interface__["data"][0]
        row = int(dist.strides[0])
        offset = geom.__array_interface__["data"][0] - address
        copy = getattr(con, "geom2", None)  # geom1, geom2 repeat geom[0], geom[1] when present
        if (
            copy is not None
            and copy.__array_interface__["data"][0] - address == offset - 4
            and np.array_equal(copy, geom[:, 1])
        ):
            offset -= 4  # read (geom2, geom[0]): aligned, and the table is symmetric
        rows = int(self.data.narena) // row
        memory = (ctypes.c_char * (rows * row)).from_address(address)
        dtype = np.dtype(
            {"names": ["dist", "key"], "formats": ["<f8", "<i8"], "offsets": [0, offset],
             "itemsize": row}
        )  # fmt: skip
        view = np.frombuffer(memoryview(memory), dtype=dtype)
        self._view = view
        self._dist, self._key = view["dist"], view["key"]
        self._address = address
        self._first = (
            ctypes.c_double.from_address(address),
            ctypes.c_int64.from_address(address + offset),
        )
        return self._view

    def any_below(self, table: np.ndarray) -> bool | None:
        """True when some contact's distance is below its pair's threshold.

        ``table`` is a flat, symmetric ``(ngeom, ngeom)`` table. Returns None when the view
        is not bound yet and there is exactly one contact (the caller checks that one).
        """
        n = self.data.ncon
        if n == 0:
            return False
        first = self._first
        if first is None:
            if self._bind() is None:
                return None
            first = self._first
            assert first is not None
        if first[0].value < table.item(first[1].value % self._modulus):
            return True
        if n == 1:
            return False
        index = np.remainder(self._key[1:n], self.modulus)
        return bool(np.count_nonzero(self._dist[1:n] < table.take(index)))

    def matches(self) -> bool:
        """True when the bound view still addresses the data's contact array (a check)."""
        if self._view is None or self.data.ncon == 0:
            return True
        return self.data.contact.dist.__array_interface__["data"][0] == self._address
