"""A search tree with several roots stored in growable numpy arrays."""

from __future__ import annotations

import numpy as np

from mj_manipulator.planning.joint_space import JointSpace


class Tree:
    """Nodes, parents and root labels of one RRT tree (a forest: every root is a start/goal).

    ``root_label[i]`` is the index of the start or goal configuration the node descends from.
    """

    def __init__(self, space: JointSpace, capacity: int = 256) -> None:
        self.space = space
        self._nodes = np.empty((capacity, space.dof))
        self._parent = np.empty(capacity, dtype=int)
        self._label = np.empty(capacity, dtype=int)
        self.size = 0

    def __len__(self) -> int:
        return self.size

    @property
    def nodes(self) -> np.ndarray:
        """View of the stored configurations, one row per node."""
        return self._nodes[: self.size]

    def _grow(self) -> None:
        cap = 2 * self._nodes.shape[0]
        for name in ("_nodes", "_parent", "_label"):
            old = getattr(self, name)
            new = np.empty((cap, *old.shape[1:]), dtype=old.dtype)
            new[: self.size] = old[: self.size]
            setattr(self, name, new)

    def add_root(self, q: np.ndarray, label: int) -> int:
        """Add a root node; returns its index."""
        return self.add(q, -1, label)

    def add(self, q: np.ndarray, parent: int, label: int | None = None) -> int:
        """Add ``q`` as a child of ``parent`` (label inherited unless given); returns its index."""
        if self.size == self._nodes.shape[0]:
            self._grow()
        i = self.size
        self._nodes[i] = q
        self._parent[i] = parent
        self._label[i] = self._label[parent] if label is None else label
        self.size += 1
        return i

    def nearest(self, q: np.ndarray) -> int:
        """Index of the node closest to ``q`` (ties broken by lowest index)."""
        d = self.space.difference(self._nodes[: self.size], q)
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def is_root(self, i: int) -> bool:
        """True when node ``i`` is a root (a start or goal configuration)."""
        return int(self._parent[i]) < 0

    def label(self, i: int) -> int:
        """Root label of node ``i``."""
        return int(self._label[i])

    def node(self, i: int) -> np.ndarray:
        """Configuration of node ``i`` (a view)."""
        return self._nodes[i]

    def path_to_root(self, i: int) -> np.ndarray:
        """Configurations from node ``i`` back to its root (inclusive), as rows."""
        idx = []
        while i >= 0:
            idx.append(i)
            i = int(self._parent[i])
        return self._nodes[idx].copy()
