"""The configs of the built-in sensors (validated dataclasses; the suite that holds them is
:class:`drivesim.sensors.suite.SensorSuiteConfig`).

Frames: the ego frame is x forward, y left, z up, origin at the rear-axle centre on the
ground (the bicycle model's reference point). Mount poses are given in that frame;
``mount_rpy_deg`` is (roll, pitch, yaw) in degrees, positive pitch tilts the sensor down
(a right-handed rotation about +y), positive yaw turns it left.

A sensor is turned off with ``{"rgb": False}``, ``{"rgb": None}`` or
``{"rgb": {"enabled": False}}``; a disabled sensor creates no camera.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from drivesim.sensors.ring import ring_vertical_tangents
from scenes.configtools import require

#: route signals of the ``state`` sensor (``waypoints`` is privileged: it hands over the geometry)
ROUTE_SIGNALS = ("waypoints", "command", "target", "none")
COMMAND_NAMES = ["command_follow", "command_left", "command_straight", "command_right", "junction_distance"]
#: the ego entries the ``state`` sensor can hold, in their order in the vector
EGO_ENTRIES = ("speed", "steering", "acceleration")

Vec3 = tuple[float, float, float]


def _check_camera(prefix: str, width: int, height: int, fov_deg: float, near: float, far: float) -> None:
    require(width > 0, f"{prefix}.width", f"must be > 0, got {width}")
    require(height > 0, f"{prefix}.height", f"must be > 0, got {height}")
    require(0.0 < fov_deg < 180.0, f"{prefix}.fov_deg", f"must be in (0, 180), got {fov_deg}")
    require(near > 0.0, f"{prefix}.near", f"must be > 0, got {near}")
    require(near < far, f"{prefix}.near", f"must be < far ({far}), got {near}")


@dataclass
class CameraGeometry:
    """Resolution, vertical field of view, clip planes and ego-frame mount of a forward camera."""

    enabled: bool = True
    width: int = 320
    height: int = 320
    fov_deg: float = 90.0
    near: float = 0.1
    far: float = 300.0
    mount_xyz: Vec3 = (2.0, 0.0, 1.6)
    mount_rpy_deg: Vec3 = (0.0, 0.0, 0.0)

    def validate(self, prefix: str) -> None:
        _check_camera(prefix, self.width, self.height, self.fov_deg, self.near, self.far)


@dataclass
class RGBConfig(CameraGeometry):
    """Forward colour camera, uint8 (H, W, 3). ``fov_deg`` is the vertical field of view."""


@dataclass
class DepthConfig(CameraGeometry):
    """Forward depth image, float32 metres along the optical axis (H, W).

    Pixels without a surface closer than ``far`` read ``far``. When the geometry
    (resolution, fov, near/far, mount) equals the RGB camera's and both are enabled, one
    camera renders both, so depth costs no extra rendering.

    ``stack`` > 1 returns the last ``stack`` frames, ``stack_stride`` steps apart, newest
    first, as (stack, H, W): one frame cannot show how fast the car ahead moves, two can
    (MetaDrive's ``stack_size``). After a reset the history is filled with the first frame.

    ``channel_axis`` gives a single frame that layout too, (1, H, W): image feature extractors
    that read channels first (Stable-Baselines3's ``NatureCNN``) then take depth.
    """

    stack: int = 1
    stack_stride: int = 1
    channel_axis: bool = False

    def validate(self, prefix: str) -> None:
        super().validate(prefix)
        require(1 <= self.stack <= 8, f"{prefix}.stack", f"must be in [1, 8] frames, got {self.stack}")
        require(1 <= self.stack_stride <= 20, f"{prefix}.stack_stride",
                f"must be in [1, 20] steps, got {self.stack_stride}")


@dataclass
class LidarConfig:
    """Spinning LiDAR emulated from a ring of depth cameras.

    Beams: ``channels`` elevations evenly spaced from ``upper_fov_deg`` down to
    ``lower_fov_deg`` × azimuths every ``horizontal_resolution_deg`` over 360°. Each beam
    returns the first surface within ``[min_range_m, range_m]``; Gaussian range noise
    (``noise_std_m``) and random drop-off (``dropoff_prob``) are applied, then the returns
    are randomly subsampled (or repeated) to exactly ``num_points`` xyz in the ego frame.
    ``intensity`` and ``labels`` add columns (:meth:`point_columns`): the ring then also
    writes each pixel's actor, and a beam takes its nearest pixel's class.
    The ring has ``ring_cameras`` cameras of ``ring_width`` × ``ring_height`` pixels;
    rendering cost scales with their pixel count.

    Defaults: 1° azimuth steps give 32 × 360 = 11,520 beams (about 8k ground/wall returns
    in a street, comfortably above N = 4096), and 4 × 128 × 40 ring pixels put roughly one
    pixel per beam in each direction, the least that keeps the bilinear read exact on
    planes. Finer azimuth or bigger rings cost CPU time per step (rendering cost ~ pixels × triangles; docs/architecture.md).
    """

    enabled: bool = True
    channels: int = 32
    upper_fov_deg: float = 10.0
    lower_fov_deg: float = -30.0
    horizontal_resolution_deg: float = 1.0
    range_m: float = 50.0
    min_range_m: float = 0.5
    noise_std_m: float = 0.0
    dropoff_prob: float = 0.0
    num_points: int = 4096
    mount_xyz: Vec3 = (1.35, 0.0, 1.9)
    ring_cameras: int = 4
    ring_width: int = 128
    ring_height: int = 40
    intensity: bool = False  # a 4th column: reflectance of the hit's class x exp(-0.004 / m x range), CARLA's form
    labels: bool = False  # a last column: the hit's semantic class id (drivesim.sensors.semantic.CLASSES)

    def point_columns(self) -> list[str]:
        """The names of a point's columns: x, y, z, then ``intensity`` and ``label`` when on."""
        return ["x", "y", "z"] + ["intensity"] * self.intensity + ["label"] * self.labels

    @property
    def azimuth_steps(self) -> int:
        return int(round(360.0 / self.horizontal_resolution_deg))

    @property
    def num_beams(self) -> int:
        return self.channels * self.azimuth_steps

    def validate(self, prefix: str) -> None:
        require(self.channels > 0, f"{prefix}.channels", f"must be > 0, got {self.channels}")
        require(-90.0 < self.upper_fov_deg < 90.0, f"{prefix}.upper_fov_deg",
                f"must be in (-90, 90), got {self.upper_fov_deg}")
        require(-90.0 < self.lower_fov_deg < 90.0, f"{prefix}.lower_fov_deg",
                f"must be in (-90, 90), got {self.lower_fov_deg}")
        fov = self.upper_fov_deg - self.lower_fov_deg
        require(fov > 0.0 or (fov == 0.0 and self.channels == 1), f"{prefix}.upper_fov_deg",
                f"vertical FOV must be > 0 (upper {self.upper_fov_deg} <= lower {self.lower_fov_deg})")
        require(0.0 < self.horizontal_resolution_deg <= 90.0, f"{prefix}.horizontal_resolution_deg",
                f"must be in (0, 90], got {self.horizontal_resolution_deg}")
        require(self.range_m > 0.0, f"{prefix}.range_m", f"must be > 0, got {self.range_m}")
        require(self.min_range_m > 0.0, f"{prefix}.min_range_m", f"must be > 0, got {self.min_range_m}")
        require(self.min_range_m < self.range_m, f"{prefix}.min_range_m",
                f"must be < range_m ({self.range_m}), got {self.min_range_m}")
        require(self.noise_std_m >= 0.0, f"{prefix}.noise_std_m", f"must be >= 0, got {self.noise_std_m}")
        require(0.0 <= self.dropoff_prob < 1.0, f"{prefix}.dropoff_prob",
                f"must be in [0, 1), got {self.dropoff_prob}")
        require(self.num_points > 0, f"{prefix}.num_points", f"must be > 0, got {self.num_points}")
        require(self.ring_cameras >= 3, f"{prefix}.ring_cameras",
                f"must be >= 3 (a camera cannot see 180 degrees), got {self.ring_cameras}")
        require(self.ring_width > 0, f"{prefix}.ring_width", f"must be > 0, got {self.ring_width}")
        require(self.ring_height > 0, f"{prefix}.ring_height", f"must be > 0, got {self.ring_height}")
        # Each ring camera covers its sector at the worst-case (sector edge) elevation;
        # beyond ~80 degrees the pinhole projection degenerates.
        top, bottom = ring_vertical_tangents(self.upper_fov_deg, self.lower_fov_deg, self.ring_cameras)
        require(top + bottom < 12.0, f"{prefix}.lower_fov_deg",
                "vertical FOV too wide for the ring cameras; add ring_cameras or narrow the FOV")


@dataclass
class StateConfig:
    """Ego state vector: [speed m/s, steering rad, acceleration m/s², then the route signal].

    ``ego`` names which of the three ego entries the vector holds (in that order). The
    acceleration is the last step's (v1 − v0) / dt, which is the last pedal times the vehicle's
    acceleration or braking limit: a policy that imitates a smooth expert can learn to copy it
    instead of reading its sensors (the "copycat" or inertia problem of behaviour cloning), so
    models that must react to what they sense may leave it out.
    ``route`` picks the route signal: ``waypoints`` (the next ``num_waypoints`` route points
    (x, y) in the ego frame, ``waypoint_spacing_m`` apart: the route's geometry, a *privileged*
    signal), ``command`` (CARLA's high-level command at the next junction, one-hot
    follow / left / straight / right, and the distance to it in metres, capped at
    ``command_horizon_m``: no geometry), ``target`` (the leaderboard's signal: the next point
    of the sparse route plan (:mod:`drivesim.roads.route_plan`: a point every ``target_spacing_m``
    metres and at each junction's entry and exit) at least ``target_min_ahead_m`` metres of route
    ahead, (x, y) in the ego frame, measured from a GPS-like position with Gaussian noise of
    ``target_noise_m`` per axis, then the command as above: no lane geometry) or ``none``. ``traffic_light`` appends the colour of
    the ego's traffic light one-hot (green / amber / red; all 0 where its lane has none) and the
    distance to its stop line, capped like the command's: what the camera shows, so a privileged
    shortcut. See :meth:`layout`."""

    enabled: bool = True
    ego: tuple[str, ...] = EGO_ENTRIES
    route: str = "waypoints"
    num_waypoints: int = 10
    waypoint_spacing_m: float = 2.0
    command_horizon_m: float = 50.0
    target_spacing_m: float = 50.0
    target_min_ahead_m: float = 7.5
    target_noise_m: float = 0.0
    traffic_light: bool = False

    def layout(self) -> list[str]:
        """The name of each entry of the vector, in order."""
        names = [name for name in EGO_ENTRIES if name in self.ego]
        if self.route == "waypoints":
            names += [f"waypoint{i}_{axis}" for i in range(self.num_waypoints) for axis in ("x", "y")]
        elif self.route == "command":
            names += COMMAND_NAMES
        elif self.route == "target":
            names += ["target_x", "target_y", *COMMAND_NAMES]
        if self.traffic_light:
            names += ["light_green", "light_amber", "light_red", "stop_line_distance"]
        return names

    @property
    def dim(self) -> int:
        return len(self.layout())

    @property
    def privileged(self) -> bool:
        """Whether the vector holds what the sensors should perceive: route geometry, the light."""
        return (self.route == "waypoints" and self.num_waypoints > 0) or self.traffic_light

    def validate(self, prefix: str) -> None:
        unknown = [name for name in self.ego if name not in EGO_ENTRIES]
        require(not unknown, f"{prefix}.ego", f"unknown entry {unknown[0]!r} (valid: {', '.join(EGO_ENTRIES)})"
                if unknown else "")
        require(len(set(self.ego)) == len(self.ego), f"{prefix}.ego", f"names an entry twice: {list(self.ego)}")
        require(not self.enabled or self.dim > 0, f"{prefix}.ego", "an enabled state needs an entry (or disable it)")
        require(self.route in ROUTE_SIGNALS, f"{prefix}.route",
                f"must be one of {', '.join(ROUTE_SIGNALS)}, got {self.route!r}")
        require(self.num_waypoints >= 0, f"{prefix}.num_waypoints", f"must be >= 0, got {self.num_waypoints}")
        require(self.waypoint_spacing_m > 0.0, f"{prefix}.waypoint_spacing_m",
                f"must be > 0, got {self.waypoint_spacing_m}")
        require(self.command_horizon_m > 0.0, f"{prefix}.command_horizon_m",
                f"must be > 0, got {self.command_horizon_m}")
        require(self.target_spacing_m >= 5.0, f"{prefix}.target_spacing_m",
                f"must be >= 5 m, got {self.target_spacing_m}")
        require(0.0 <= self.target_min_ahead_m < self.target_spacing_m, f"{prefix}.target_min_ahead_m",
                f"must be in [0, target_spacing_m), got {self.target_min_ahead_m}")
        require(self.target_noise_m >= 0.0, f"{prefix}.target_noise_m", f"must be >= 0, got {self.target_noise_m}")


@dataclass
class NamedCamerasConfig:
    """Extra colour cameras, each in the observation under its own name: ``views`` maps a name
    (lower case, digits, ``_``; not a sensor's name) to a camera's geometry (the keys of
    :class:`CameraGeometry`: width, height, fov_deg, near, far, mount_xyz, mount_rpy_deg), e.g.
    ``{"left": {"mount_rpy_deg": [0, 0, 90]}, "rear": {"mount_xyz": [-1, 0, 1.6],
    "mount_rpy_deg": [0, 0, 180]}}``. Off by default; each view renders one more camera."""

    enabled: bool = False
    views: dict = field(default_factory=dict)

    def geometries(self) -> dict[str, CameraGeometry]:
        """Each view's validated geometry, by name."""
        from scenes.configtools import from_dict

        return {name: from_dict(CameraGeometry, {"enabled": True, **dict(view or {})}, f"sensors.cameras.views.{name}")
                for name, view in self.views.items()}

    def validate(self, prefix: str) -> None:
        import re

        from drivesim.sensors.base import SENSOR_TYPES

        for name, view in self.views.items():
            key = f"{prefix}.views.{name}"
            require(isinstance(name, str) and re.fullmatch(r"[a-z][a-z0-9_]*", name) is not None, key,
                    "a view's name must be lower case letters, digits and _ (it is an observation key)")
            require(name not in SENSOR_TYPES, key, f"{name!r} is a sensor's observation key; pick another name")
            require(view is None or isinstance(view, dict), key, f"expected a dict, got {type(view).__name__}")
            require("enabled" not in (view or {}), f"{key}.enabled", "a view is on while it is listed")
        require(not self.enabled or bool(self.views), f"{prefix}.views", "enabled cameras need at least one view")
        self.geometries()  # each view's keys, types and ranges


@dataclass
class SemanticConfig(CameraGeometry):
    """Forward semantic camera, uint8 (H, W) class ids (:data:`drivesim.sensors.semantic.CLASSES`,
    palette :data:`~drivesim.sensors.semantic.PALETTE`). Off by default; its defaults are the
    RGB camera's geometry, so with both at their defaults the pixels line up one for one."""

    enabled: bool = False


@dataclass
class RadarConfig:
    """Forward radar in CARLA's form: up to ``num_detections`` detections per step, each
    (range m, azimuth rad + left, altitude rad + up, radial velocity m/s + receding).

    Beams: a ``rows`` × ``cols`` grid over ``horizontal_fov_deg`` × ``vertical_fov_deg``
    (rendered as one small inverse-depth camera at ``mount_xyz``); a beam that hits a surface
    within ``range_m`` is a detection, moving or not. Each step ``num_detections`` of them are
    drawn at random (CARLA's random rays per frame); the unused rows are all zero (no hit has
    range 0). The radial velocity is the hit object's velocity relative to the sensor along
    the beam, from the actors' true velocities (static scenery moves at minus the ego's speed;
    the sensor moves with the ego's velocity, its turning rate is left out).
    Gaussian noise on range (``range_noise_m``) and velocity (``velocity_noise_mps``).
    Off by default: observations of the ``-v0`` tasks do not change.
    """

    enabled: bool = False
    horizontal_fov_deg: float = 30.0
    vertical_fov_deg: float = 10.0
    range_m: float = 100.0
    rows: int = 8
    cols: int = 32
    num_detections: int = 64
    range_noise_m: float = 0.0
    velocity_noise_mps: float = 0.0
    mount_xyz: Vec3 = (2.3, 0.0, 0.6)

    def validate(self, prefix: str) -> None:
        require(0.0 < self.horizontal_fov_deg < 120.0, f"{prefix}.horizontal_fov_deg",
                f"must be in (0, 120), got {self.horizontal_fov_deg}")
        require(0.0 < self.vertical_fov_deg < 90.0, f"{prefix}.vertical_fov_deg",
                f"must be in (0, 90), got {self.vertical_fov_deg}")
        require(self.range_m > 0.0, f"{prefix}.range_m", f"must be > 0, got {self.range_m}")
        require(self.rows > 0, f"{prefix}.rows", f"must be > 0, got {self.rows}")
        require(self.cols > 0, f"{prefix}.cols", f"must be > 0, got {self.cols}")
        require(1 <= self.num_detections <= self.rows * self.cols, f"{prefix}.num_detections",
                f"must be in [1, rows * cols = {self.rows * self.cols}], got {self.num_detections}")
        require(self.range_noise_m >= 0.0, f"{prefix}.range_noise_m", f"must be >= 0, got {self.range_noise_m}")
        require(self.velocity_noise_mps >= 0.0, f"{prefix}.velocity_noise_mps",
                f"must be >= 0, got {self.velocity_noise_mps}")
