"""SensorRig: the ego's sensors as one object — their cameras, the frame pipeline, timing, spaces.

The env asks the rig for its camera configs (ManiSkill creates the cameras), hands it the
created cameras (:meth:`SensorRig.attach`), and per step calls :meth:`submit_frame` as soon
as every pose is set, :meth:`during_render` for the work that needs no pictures, and
:meth:`observe` for the observation dict. SAPIEN renders asynchronously (lavapipe on the CPU
cores), so everything between the submission and the read-back overlaps rendering.

The frame goes in two waves (see :mod:`drivesim.sensors.base`): the cameras of sensors that
render first (the LiDAR ring) are submitted by :meth:`submit_frame`; :meth:`observe` reads
them back, submits the others and reads the first wave's sensors while those render. With no
first-wave sensor every camera is submitted at once.
"""
from __future__ import annotations

import time
from typing import Any, Callable, Mapping, Sequence

import gymnasium as gym
import torch

from drivesim.maniskill_adapter import read_cpu_picture
from drivesim.sensors.base import SENSOR_TYPES, Pictures, Sensor
from drivesim.sensors.suite import SensorSuiteConfig


class SensorRig:
    """The enabled sensors of ``cfg``, in observation order.

    ``timing`` sums seconds over steps (``drivesim-bench env`` reads it): ``submit_s`` submitting
    frames, ``render_s`` waiting for and reading back pictures, ``<sensor>_s`` each sensor's
    read, ``sense_s`` whole observations; ``num_obs`` counts observations."""

    def __init__(self, cfg: SensorSuiteConfig, device: torch.device):
        self.cfg, self.device = cfg, device
        self.sensors: dict[str, Sensor] = {name: SENSOR_TYPES[name](getattr(cfg, name), cfg, device)
                                           for name in cfg.enabled}
        self._first_wave = [s for s in self.sensors.values() if s.renders_first]
        self._second_wave = [s for s in self.sensors.values() if not s.renders_first]
        self.timing: dict[str, float] = {"render_s": 0.0, "submit_s": 0.0, "sense_s": 0.0, "num_obs": 0,
                                         **{f"{name}_s": 0.0 for name in self.sensors}}
        self.noise_gen: torch.Generator | None = None
        self._cameras: dict[str, Any] = {}
        self._textures: dict[str, list[str]] = {}
        self._first: list[str] = []
        self._rest: list[str] = []
        self._prepare_frame: Callable[[], None] = lambda: None
        self._direct_read = False
        self._pending = False
        self._unsubmitted: list[str] = []

    # ------------------------------------------------------------------ set-up
    def camera_configs(self, mount: Any) -> list:
        """ManiSkill camera configs of every enabled sensor, mounted on ``mount``."""
        return [c for sensor in self.sensors.values() for c in sensor.camera_configs(mount)]

    @property
    def single_observation_space(self) -> gym.spaces.Dict:
        """One key per sensor; a sensor whose space is a ``Dict`` (the named cameras) gives its keys."""
        spaces: dict[str, gym.Space] = {}
        for name, sensor in self.sensors.items():
            space = sensor.space()
            spaces.update(space.spaces if isinstance(space, gym.spaces.Dict) else {name: space})
        return gym.spaces.Dict(spaces)

    def attach(self, cameras: Mapping[str, Any], prepare_frame: Callable[[], None], direct_read: bool) -> None:
        """Take the cameras ManiSkill created (uid -> camera). ``prepare_frame`` readies the scene
        for a frame (hides the ego body, updates the render state); ``direct_read``: CPU
        rendering, where pictures are wrapped without a copy."""
        self._cameras = dict(cameras)
        self._textures = {uid: list(cam.config.shader_config.texture_names) for uid, cam in self._cameras.items()}
        first = [uid for s in self._first_wave for uid in s.reads_cameras()]
        self._first = [uid for uid in self._cameras if uid in first]
        self._rest = [uid for uid in self._cameras if uid not in first]
        self._prepare_frame, self._direct_read = prepare_frame, direct_read

    def reseed(self, seed: int) -> None:
        """Restart the sensor noise stream (LiDAR drop-off, range noise, subsampling)."""
        self.noise_gen = torch.Generator(device=self.device)
        self.noise_gen.manual_seed(seed)

    # ------------------------------------------------------------------ a frame
    def submit_frame(self) -> None:
        """Submit this step's first wave (or every camera when there is none); once per frame."""
        if not self._cameras or self._pending:
            return
        t0 = time.perf_counter()
        self._prepare_frame()
        self._unsubmitted = list(self._rest) if self._first else []
        for uid in self._first or self._rest:
            self._cameras[uid].capture()
        self._pending = True
        self.timing["submit_s"] += time.perf_counter() - t0

    def during_render(self, env: Any) -> None:
        """Each sensor's picture-free work for this step, while the frame renders."""
        for sensor in self.sensors.values():
            sensor.during_render(env, self.noise_gen)

    def observe(self, env: Any) -> dict[str, torch.Tensor]:
        """This step's observation: {sensor name: batched tensor}, in observation order."""
        t0 = time.perf_counter()
        self._take_submitted_frame()
        wait, out = 0.0, {}
        if self._first:
            t_w = time.perf_counter()
            pictures = self._collect(self._first)
            self._submit_rest()  # the other cameras render while the first wave is read
            wait += time.perf_counter() - t_w
            self._read(self._first_wave, pictures, env, out)
        t_w = time.perf_counter()
        self._submit_rest()  # a no-op when the first wave submitted them
        pictures = self._collect(self._rest)
        wait += time.perf_counter() - t_w
        self._read(self._second_wave, pictures, env, out)
        self.timing["render_s"] += wait
        self.timing["sense_s"] += time.perf_counter() - t0
        self.timing["num_obs"] += 1
        return {key: value for name in self.sensors for key, value in
                (out[name].items() if isinstance(out[name], dict) else [(name, out[name])])}

    def render_frame(self) -> Pictures:
        """Render every camera once (or collect the frame already submitted): raw pictures by
        camera and texture name (benchmarks and tests)."""
        if not self._cameras:
            return {}
        self._take_submitted_frame()
        self._submit_rest()
        return self._collect(list(self._cameras))

    # ------------------------------------------------------------------ internals
    def _read(self, sensors: Sequence[Sensor], pictures: Pictures, env: Any, out: dict) -> None:
        for sensor in sensors:
            t0 = time.perf_counter()
            out[sensor.name] = sensor.read(pictures, env, self.noise_gen)
            self.timing[f"{sensor.name}_s"] += time.perf_counter() - t0

    def _submit_rest(self) -> None:
        t0 = time.perf_counter()
        for uid in self._unsubmitted:
            self._cameras[uid].capture()
        self._unsubmitted = []
        self.timing["submit_s"] += time.perf_counter() - t0

    def _take_submitted_frame(self) -> None:
        """Make sure this step's frame is submitted and mark it consumed (its pictures are read next)."""
        self.submit_frame()
        self._pending = False

    def _collect(self, uids: Sequence[str]) -> dict[str, dict[str, torch.Tensor]]:
        """Wait for the submitted pictures of cameras ``uids``; raw pictures by camera and texture."""
        out = {}
        for uid in uids:
            cam, textures = self._cameras[uid], self._textures[uid]
            if self._direct_read:
                out[uid] = {t: torch.from_numpy(read_cpu_picture(cam, t))[None] for t in textures}
            else:
                out[uid] = dict(zip(textures, cam.camera.get_picture(textures)))
        return out
