"""TSR templates: regions described in an object's frame, placed once the object pose is known."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mj_manipulator.core.transforms import validate_pose
from mj_manipulator.tsr.core import TSR, validate_bounds

__all__ = ["TSRTemplate", "instantiate_all"]


@dataclass(frozen=True, eq=False)
class TSRTemplate:
    """A TSR whose frame is given relative to an object: ``T0_w = T_world_object @ T_object_w``.

    ``Tw_e`` and ``Bw`` are those of the resulting :class:`~mj_manipulator.tsr.core.TSR`.
    ``name`` says what the region is for (e.g. ``"cylinder_side"``).
    """

    T_object_w: np.ndarray
    Tw_e: np.ndarray
    Bw: np.ndarray
    name: str = ""
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for attr, value in (
            ("T_object_w", validate_pose(self.T_object_w, "T_object_w")),
            ("Tw_e", validate_pose(self.Tw_e, "Tw_e")),
            ("Bw", validate_bounds(self.Bw)),
        ):
            value = np.array(value, dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, attr, value)
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a str, got {type(self.name).__name__}")
        object.__setattr__(self, "info", dict(self.info))

    def instantiate(self, T_world_object) -> TSR:
        """The world-frame TSR for an object at ``T_world_object``."""
        T_world_object = validate_pose(T_world_object, "T_world_object")
        return TSR(T_world_object @ self.T_object_w, self.Tw_e, self.Bw)

    def reanchored(self, T_anchor_object) -> TSRTemplate:
        """The same template for objects whose pose is given by another frame ("anchor").

        ``T_anchor_object`` is this template's object frame seen from the anchor; e.g. for an
        object with a bottom-centre origin and templates about its centre,
        ``template.reanchored(make_pose(translation=[0, 0, h / 2]))`` instantiates on the
        bottom-centre pose.
        """
        T = validate_pose(T_anchor_object, "T_anchor_object")
        return TSRTemplate(T @ self.T_object_w, self.Tw_e, self.Bw, self.name, self.info)

    def in_object_frame(self) -> TSR:
        """The region with the object frame taken as the world (object at the identity)."""
        return TSR(self.T_object_w, self.Tw_e, self.Bw)

    def to_dict(self) -> dict[str, Any]:
        """Plain-list dictionary (JSON/YAML friendly)."""
        return {
            "T_object_w": self.T_object_w.tolist(),
            "Tw_e": self.Tw_e.tolist(),
            "Bw": self.Bw.tolist(),
            "name": self.name,
            "info": dict(self.info),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TSRTemplate:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, Mapping):
            raise TypeError(f"data must be a mapping, got {type(data).__name__}")
        missing = [k for k in ("T_object_w", "Tw_e", "Bw") if k not in data]
        if missing:
            raise ValueError(f"data is missing keys {missing}")
        return cls(
            data["T_object_w"],
            data["Tw_e"],
            data["Bw"],
            name=data.get("name", ""),
            info=data.get("info", {}),
        )


def instantiate_all(templates: Iterable[TSRTemplate], T_world_object) -> list[TSR]:
    """World-frame TSRs of several templates for one object pose."""
    T_world_object = validate_pose(T_world_object, "T_world_object")
    return [template.instantiate(T_world_object) for template in templates]
