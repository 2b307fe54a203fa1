"""Sensor/vehicle config parsing: defaults, overrides, and named errors (no SAPIEN)."""
import math

import pytest

from drivesim.sensors.suite import SensorSuiteConfig
from drivesim.world.vehicle import VehicleConfig


def test_defaults_follow_the_paper():
    cfg = SensorSuiteConfig.from_dict(None)
    assert (cfg.rgb.width, cfg.rgb.height) == (320, 320)
    assert cfg.lidar.channels == 32 and cfg.lidar.num_points == 4096
    assert (cfg.lidar.upper_fov_deg, cfg.lidar.lower_fov_deg) == (10.0, -30.0)
    assert cfg.lidar.range_m == 50.0 and cfg.lidar.noise_std_m == 0.0 and cfg.lidar.dropoff_prob == 0.0
    assert cfg.enabled == ("rgb", "depth", "lidar", "state")
    assert cfg.depth_shares_rgb_camera


def test_overrides_and_disabling():
    cfg = SensorSuiteConfig.from_dict({"rgb": False, "depth": {"width": 64, "height": 48},
                                       "lidar": {"channels": 16, "mount_xyz": [0, 0, 2]}, "state": None})
    assert cfg.enabled == ("depth", "lidar")
    assert cfg.depth.width == 64 and cfg.lidar.channels == 16
    assert cfg.lidar.mount_xyz == (0.0, 0.0, 2.0)
    assert not cfg.depth_shares_rgb_camera
    assert SensorSuiteConfig.from_dict({"lidar": {"enabled": False}}).enabled == ("rgb", "depth", "state")
    # a different depth resolution gets its own camera
    assert not SensorSuiteConfig.from_dict({"depth": {"width": 64}}).depth_shares_rgb_camera


@pytest.mark.parametrize("sensors, key", [
    ({"sonar": {}}, "sensors.sonar"),
    ({"lidar": {"chanels": 32}}, "sensors.lidar.chanels"),
    ({"lidar": {"channels": 0}}, "sensors.lidar.channels"),
    ({"lidar": {"channels": -3}}, "sensors.lidar.channels"),
    ({"lidar": {"channels": 32.0}}, "sensors.lidar.channels"),
    ({"lidar": {"channels": True}}, "sensors.lidar.channels"),
    ({"lidar": {"num_points": 0}}, "sensors.lidar.num_points"),
    ({"lidar": {"upper_fov_deg": -30.0, "lower_fov_deg": -30.0}}, "sensors.lidar.upper_fov_deg"),
    ({"lidar": {"min_range_m": 60.0}}, "sensors.lidar.min_range_m"),
    ({"lidar": {"dropoff_prob": 1.0}}, "sensors.lidar.dropoff_prob"),
    ({"lidar": {"noise_std_m": -0.1}}, "sensors.lidar.noise_std_m"),
    ({"lidar": {"ring_width": 0}}, "sensors.lidar.ring_width"),
    ({"lidar": {"horizontal_resolution_deg": 0.0}}, "sensors.lidar.horizontal_resolution_deg"),
    ({"rgb": {"fov_deg": 0.0}}, "sensors.rgb.fov_deg"),
    ({"rgb": {"width": 0}}, "sensors.rgb.width"),
    ({"rgb": {"near": 10.0, "far": 5.0}}, "sensors.rgb.near"),
    ({"rgb": {"near": 5.0, "far": 5.0}}, "sensors.rgb.near"),
    ({"depth": {"height": 0}}, "sensors.depth.height"),
    ({"depth": {"fov_deg": -1}}, "sensors.depth.fov_deg"),
    ({"depth": {"mount_xyz": [0, 0]}}, "sensors.depth.mount_xyz"),
    ({"depth": {"mount_xyz": [0, 0, "up"]}}, "sensors.depth.mount_xyz[2]"),
    ({"state": {"num_waypoints": -1}}, "sensors.state.num_waypoints"),
    ({"state": {"route": "gps"}}, "sensors.state.route"),
    ({"state": {"command_horizon_m": 0}}, "sensors.state.command_horizon_m"),
    ({"rgb": "yes"}, "sensors.rgb"),
    ("all", "sensors"),
])
def test_bad_input_names_the_key(sensors, key):
    with pytest.raises(ValueError) as err:
        SensorSuiteConfig.from_dict(sensors)
    assert str(err.value).startswith(key + ":"), str(err.value)


def test_vehicle_config_validation():
    assert VehicleConfig.from_dict({"wheelbase": 3}).wheelbase == 3.0
    with pytest.raises(ValueError, match=r"^vehicle\.max_steer:"):
        VehicleConfig.from_dict({"max_steer": math.pi})
    with pytest.raises(ValueError, match=r"^vehicle\.wheelbase:"):
        VehicleConfig.from_dict({"wheelbase": 0})
    with pytest.raises(ValueError, match=r"^vehicle\.mass:"):
        VehicleConfig.from_dict({"mass": 1500})


def test_settings_of_a_section_that_is_off_are_refused_not_ignored():
    """Settings for a sensor or world feature that is off by default, left off, would do nothing:
    refused naming the key; with enabled they take effect; a saved config round-trips."""
    import pytest

    from drivesim.sensors.suite import SensorSuiteConfig
    from drivesim.world.weather import WeatherConfig
    from scenes.configtools import from_dict

    with pytest.raises(ValueError, match=r"^sensors\.semantic\.width: set while sensors\.semantic is off"):
        SensorSuiteConfig.from_dict({"semantic": {"width": 64, "height": 64}})
    with pytest.raises(ValueError, match=r"^sensors\.radar\.num_detections: .*add sensors\.radar\.enabled=true"):
        SensorSuiteConfig.from_dict({"radar": {"enabled": False, "num_detections": 128}})
    on = SensorSuiteConfig.from_dict({"semantic": {"enabled": True, "width": 64, "height": 64}})
    assert "semantic" in on.enabled and on.configs["semantic"].width == 64
    assert SensorSuiteConfig.from_dict(SensorSuiteConfig.from_dict(None).to_dict()) == SensorSuiteConfig.from_dict(None)
    field = next(f for f in WeatherConfig.__dataclass_fields__ if f != "enabled")
    default = getattr(WeatherConfig(), field)
    other = (not default) if isinstance(default, bool) else (default + 1 if isinstance(default, (int, float)) else None)
    if other is not None:
        with pytest.raises(ValueError, match=rf"^world\.weather\.{field}: set while world\.weather is off"):
            from_dict(WeatherConfig, {field: other}, "world.weather")
