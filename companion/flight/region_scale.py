"""The mission's scale from its simulated region, where the file gives none.

``mission.scale_m`` sizes every default length (``companion.config.scale``);
it should be about a third of the region's width. Without it the scale comes
from the distance between readings over the paper's 0.2 m: 25 m at 5 m/s
and 1 Hz, where a field-scale region is ~300 m wide, and the follower's
lengths (its look-ahead, its closure radius) are then far too short for the
region (field-hotspot without ``scale_m`` ended ``suspect``, three closures
not believed). Where the file has an aerial ``sim.field`` (a dose-rate map
read from the air, the field-scale case) with a closed boundary at the
threshold through the start, :func:`scaled_to_region` takes a third of that
boundary's width instead (:func:`region_width_m`: its extent across its
narrower principal axis, the width a crew would measure). Elsewhere, a
derived scale far from it is warned of (:func:`scale_warning`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from companion.config import MissionFile, load_mission
from companion.config.base import read_yaml
from companion.flight.pricing import simulated_boundary

__all__ = ["FAR_FACTOR", "region_width_m", "scale_warning", "scaled_to_region"]

_THIRD = 1.0 / 3.0  # the scale is about a third of the region's width
FAR_FACTOR = 2.0  # a derived scale this many times off a third of the width: warned


def region_width_m(mission: MissionFile) -> float | None:
    """The simulated region's width [m]: its boundary's extent across its narrower axis.

    The boundary is the one ``check`` prices (the line seen at the threshold
    through the start, on a coarse grid); None without a ``sim.field`` or a
    closed boundary there.
    """
    if "field" not in mission.sim.model_fields_set:
        return None
    found = simulated_boundary(mission)
    if found is None:
        return None
    ring = found[1] - found[1].mean(axis=0)
    _, vectors = np.linalg.eigh(np.cov(ring.T))
    across = ring @ vectors[:, 0]  # along the eigenvector of the smaller variance
    return float(across.max() - across.min())


def _derived_from_spacing(mission: MissionFile) -> bool:
    return mission.scale_why.startswith("from the ")


def scaled_to_region(path: str | Path, mission: MissionFile) -> MissionFile:
    """``mission`` with ``scale_m`` a third of its simulated region's width, where it had none.

    Only where the scale would come from the readings' spacing and the file
    has an aerial ``sim.field`` with a closed boundary through the start;
    the mission as it was otherwise. ``check`` prints where s came from.
    """
    if not _derived_from_spacing(mission) or mission.sim.detector.model != "aerial":
        return mission
    width = region_width_m(mission)
    if width is None:
        return mission
    raw = read_yaml(path)
    if "name" not in raw:
        raw = {"name": Path(path).stem, **raw}
    raw.setdefault("mission", {})["scale_m"] = round(_THIRD * width, 1)
    scaled = load_mission(path, raw)
    scaled._scale_why = (  # the schema's own record of where s came from
        f"a third of the simulated region's {width:.0f} m width: the file has no "
        f"mission.scale_m, and the readings' spacing gave {mission.mission.scale_m:.3g}"
    )
    return scaled


def scale_warning(mission: MissionFile) -> str | None:
    """A sentence where a scale derived from the readings' spacing is far from a third of
    the simulated region's width (:data:`FAR_FACTOR`); None otherwise."""
    if not _derived_from_spacing(mission):
        return None
    width = region_width_m(mission)
    if width is None:
        return None
    s = mission.mission.scale_m or 1.0
    if 1.0 / FAR_FACTOR <= s / (_THIRD * width) <= FAR_FACTOR:
        return None
    return (
        f"mission.scale_m is derived as {s:.3g} m ({mission.scale_why}), far from a third of "
        f"the simulated region's {width:.0f} m width: the follower's lengths (look-ahead, "
        f"closure radius) will not fit the region; give mission.scale_m {_THIRD * width:.0f}"
    )
