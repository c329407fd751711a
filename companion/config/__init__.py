"""Mission files: YAML in, frozen validated models out. The schema's one home.

One file describes a survey: the local frame's ``origin``, the ``sensor`` on
MAVLink, the ``mission`` (threshold, tracker and its gains, speeds, budget)
and, for the simulator only, ``sim`` (the field, the vehicle, the faults).
Defaults live in the models and nowhere else; a file holding only the keys of
``docs/missions.md``'s minimal example is a complete mission.

- ``base``: the errors that name a file's field (``ConfigError``) or the
  key whose field is too large to simulate, the frozen base model, YAML;
- ``vehicle``: ``origin`` and ``sensor``, the real world both sides read;
- ``mission``: the companion's ``mission`` section and the whole file;
- ``sim``, ``sim_vehicle``, ``faults``: the simulator's ``sim`` section. The
  fake autopilot reads a mission through ``load_sim_mission`` and imports
  nothing else of the companion.

>>> mission = MissionFile.model_validate({"mission": {"start_m": [3.0, 2.0]}})
>>> mission.mission.tracker.method
'contour'
"""

from companion.config.base import (
    ConfigError,
    FieldTooLargeError,
    format_validation_error,
    read_yaml,
)
from companion.config.dose import (
    CS137_AIR_ATTENUATION_PER_M,
    count_rate_at_height,
    height_factor,
    to_uSv_h,
)
from companion.config.faults import FaultsConfig
from companion.config.link import (
    LinkConfig,
    SigningConfig,
    passphrase_key,
    read_signing_key,
)
from companion.config.mission import (
    COUNT_FLOOR,
    AcquireConfig,
    AltitudeLimits,
    CircleFence,
    ContourConfig,
    DoseThreshold,
    EkfConfig,
    EstimatorConfig,
    FailsafeConfig,
    Interpolation,
    LawnmowerConfig,
    MissionConfig,
    MissionFile,
    PolygonFence,
    Steering,
    TrackerConfig,
    TrackerMethod,
    load_mission,
)
from companion.config.sim import (
    DetectorConfig,
    FieldComponent,
    FieldConfig,
    NoiseConfig,
    RasterConfig,
    SimConfig,
    SimMissionFile,
    check_detector,
    load_sim_mission,
    mission_context,
)
from companion.config.sim_vehicle import VehicleConfig
from companion.config.source import LinesSource, MavlinkSource, RadiacodeSource, SourceConfig
from companion.config.vehicle import Origin, SensorCalibration, SensorConfig

__all__ = [
    "COUNT_FLOOR",
    "CS137_AIR_ATTENUATION_PER_M",
    "AcquireConfig",
    "AltitudeLimits",
    "CircleFence",
    "ConfigError",
    "ContourConfig",
    "DetectorConfig",
    "DoseThreshold",
    "EkfConfig",
    "EstimatorConfig",
    "FailsafeConfig",
    "FaultsConfig",
    "FieldComponent",
    "FieldConfig",
    "FieldTooLargeError",
    "Interpolation",
    "LawnmowerConfig",
    "LinesSource",
    "LinkConfig",
    "MavlinkSource",
    "MissionConfig",
    "MissionFile",
    "NoiseConfig",
    "Origin",
    "PolygonFence",
    "RadiacodeSource",
    "RasterConfig",
    "SensorCalibration",
    "SensorConfig",
    "SigningConfig",
    "SimConfig",
    "SimMissionFile",
    "SourceConfig",
    "Steering",
    "TrackerConfig",
    "TrackerMethod",
    "VehicleConfig",
    "check_detector",
    "count_rate_at_height",
    "format_validation_error",
    "height_factor",
    "load_mission",
    "load_sim_mission",
    "mission_context",
    "passphrase_key",
    "read_signing_key",
    "read_yaml",
    "to_uSv_h",
]
