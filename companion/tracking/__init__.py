"""The sans-IO boundary-tracking core: no I/O, no clock, no asyncio, no MAVLink."""

from companion.tracking.acquire import ReferenceFinder
from companion.tracking.base import BoundaryEstimate, Tracker, make_tracker
from companion.tracking.contour import ContourTracker
from companion.tracking.ekf import ReadingFilter
from companion.tracking.lawnmower import LawnmowerTracker
from companion.tracking.polar import ExploredPoint, PolarTracker
from companion.tracking.records import Measurement, PositionTarget, TrackerState, TrackerStatus

__all__ = [
    "BoundaryEstimate",
    "ContourTracker",
    "ExploredPoint",
    "LawnmowerTracker",
    "Measurement",
    "PolarTracker",
    "PositionTarget",
    "ReadingFilter",
    "ReferenceFinder",
    "Tracker",
    "TrackerState",
    "TrackerStatus",
    "make_tracker",
]
