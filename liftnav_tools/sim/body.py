"""A simulated robot's body: a sphere of the robot description's radius flying in the world frame
(z up), which holds a pose, flies a timed trajectory at that trajectory's own timing, brakes to
rest and turns in place to look around, never beyond its speed and acceleration limits.

Tracking is a PD law on the trajectory's reference at the body's clock: the commanded
acceleration is the reference's own plus kp (p_ref - p) + kd (v_ref - v), clipped to a_max; the
velocity is clipped to v_max. The gains make the error dynamics critically damped (natural
frequency 3 rad/s: at most 1.5 cm off a planned trajectory in the tests). The camera looks
along the direction of travel at a set pitch; while the body turns in place, along its heading."""

import enum
from dataclasses import dataclass

import numpy as np

from liftnav.geometry import look_at
from liftnav.robot_description import RobotDescription


class Mode(enum.Enum):
    IDLE = "idle"  # at rest where it is
    LOOKING_AROUND = "looking_around"  # turning in place
    TRACKING = "tracking"  # flying a trajectory
    BRAKING = "braking"  # slowing to rest within a_max


_ROBOT = RobotDescription()


@dataclass(frozen=True)
class BodyLimits:
    v_max_mps: float = _ROBOT.v_max_mps  # the robot description's: the planner times trajectories under them
    a_max_mps2: float = _ROBOT.a_max_mps2
    yaw_rate_radps: float = 1.0  # turning in place and towards the direction of travel
    kp_per_s2: float = 9.0
    kd_per_s: float = 6.0

    @classmethod
    def of(cls, robot: RobotDescription) -> "BodyLimits":
        return cls(v_max_mps=robot.v_max_mps, a_max_mps2=robot.a_max_mps2)


REST_SPEED_MPS = 0.01  # slower than this counts as at rest
END_TOLERANCE_M = 0.01  # a trajectory is done when the body rests this close to its end
RISE_S_PER_M = 5.0  # a look-around's rise: 0.3 m in 2.5 s, far within the limits


class Body:
    def __init__(self, position_m, *, yaw_rad: float = 0.0, limits: BodyLimits = BodyLimits()) -> None:
        self.position_m = np.asarray(position_m, np.float64).copy()
        self.velocity_mps = np.zeros(3)
        self.yaw_rad = float(yaw_rad)
        self.limits = limits
        self.mode = Mode.IDLE
        self._points_m: np.ndarray | None = None
        self._times_s: np.ndarray | None = None
        self._velocities_mps: np.ndarray | None = None
        self._clock_s = 0.0  # the trajectory's time
        self._turn_left_rad = 0.0
        self._rise_m = 0.0

    # --- commands -------------------------------------------------------------------------------

    def follow(self, points_world_m: np.ndarray, times_s: np.ndarray, *, join_at_s: float = 0.0) -> None:
        """Flies this trajectory from its time join_at_s on (it starts where the body was when it
        was planned from its pose: a body in motion joins it that much later); replaces whatever
        the body was doing."""
        points, times = np.asarray(points_world_m, np.float64), np.asarray(times_s, np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2 or len(times) != len(points):
            raise ValueError(f"a trajectory needs (N >= 2, 3) points and N times, got {points.shape}, {times.shape}")
        if np.any(np.diff(times) <= 0):
            raise ValueError("a trajectory's times must increase")
        self._set_reference(points, times - times[0])
        self._clock_s = float(np.clip(join_at_s, 0.0, self._times_s[-1]))
        self._turn_left_rad = 0.0
        self.mode = Mode.TRACKING

    def brake(self) -> None:
        """Stops where it is: decelerates at up to a_max to rest, then holds that point."""
        self._points_m = self._times_s = None
        self._turn_left_rad = 0.0  # a look-around ends too
        self.mode = Mode.BRAKING if self.speed_mps >= REST_SPEED_MPS else Mode.IDLE

    def look_around(self, turns: float = 1.0, *, rise_m: float = 0.0) -> None:
        """Turns in place (from rest: it brakes first) by `turns` full turns at yaw_rate; with
        rise_m, then rises by rise_m (eased in and out, still turning) and turns as much again, so
        that everything around is seen from two camera positions rise_m apart."""
        self.brake()
        self._rise_m = rise_m if turns > 0 else 0.0
        self._turn_left_rad = 2 * np.pi * turns
        if self.mode is Mode.IDLE:
            self._begin_look_around()

    def _begin_look_around(self) -> None:
        self.mode = Mode.LOOKING_AROUND
        if not self._rise_m:
            return
        turn_s = self._turn_left_rad / self.limits.yaw_rate_radps
        rise_s = RISE_S_PER_M * abs(self._rise_m) + 1.0
        times = np.concatenate([[0.0], turn_s + np.linspace(0.0, rise_s, 30), [2 * turn_s + rise_s]])
        ease = np.concatenate([[0.0], 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, 30)), [1.0]])
        self._set_reference(self.position_m + np.outer(ease * self._rise_m, [0.0, 0.0, 1.0]), times)
        self._turn_left_rad = self.limits.yaw_rate_radps * times[-1]  # turning all the while

    def _set_reference(self, points_m: np.ndarray, times_s: np.ndarray) -> None:
        """The timed path the PD law tracks from now (its clock at 0), velocities by differences."""
        self._points_m, self._times_s, self._clock_s = points_m, times_s, 0.0
        self._velocities_mps = np.gradient(points_m, times_s, axis=0)

    # --- state ----------------------------------------------------------------------------------

    @property
    def speed_mps(self) -> float:
        return float(np.linalg.norm(self.velocity_mps))

    @property
    def at_rest(self) -> bool:
        return self.speed_mps < REST_SPEED_MPS

    def remaining_path(self) -> np.ndarray:
        """The part of the trajectory still ahead (from the body's position on), (K, 3); empty
        when it follows none."""
        if self._points_m is None or self.mode is not Mode.TRACKING:
            return np.zeros((0, 3))
        ahead = self._points_m[self._times_s > self._clock_s]
        return np.vstack([self.position_m, ahead])

    def remaining_s(self) -> float:
        if self._times_s is None or self.mode is not Mode.TRACKING:
            return 0.0
        return max(0.0, float(self._times_s[-1] - self._clock_s))

    def world_from_base(self) -> np.ndarray:
        """The body's pose: x forward along the heading, z up."""
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        pose = np.eye(4)
        pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        pose[:3, 3] = self.position_m
        return pose

    def world_from_camera(self, pitch_rad: float) -> np.ndarray:
        """The camera's pose (OpenCV: z forward, y down) at the body's centre, looking along the
        heading, pitched up by pitch_rad (negative: down)."""
        c = np.cos(pitch_rad)
        forward = np.array([c * np.cos(self.yaw_rad), c * np.sin(self.yaw_rad), np.sin(pitch_rad)])
        return look_at(self.position_m, self.position_m + forward)

    # --- simulation -----------------------------------------------------------------------------

    def step(self, dt_s: float) -> None:
        """Advances the body by dt_s (a few tens of milliseconds at most for the law to hold)."""
        lim = self.limits
        tracks = self.mode is Mode.TRACKING or (self.mode is Mode.LOOKING_AROUND and self._points_m is not None)
        if tracks:
            self._clock_s += dt_s
            p_ref, v_ref, a_ref = self._reference(self._clock_s)
            command = a_ref + lim.kp_per_s2 * (p_ref - self.position_m) + lim.kd_per_s * (v_ref - self.velocity_mps)
        else:  # braking, or holding still: the velocity away at once, within a_max below
            command = -self.velocity_mps / dt_s
        norm = np.linalg.norm(command)
        if norm > lim.a_max_mps2:
            command *= lim.a_max_mps2 / norm
        velocity = self.velocity_mps + command * dt_s
        speed = np.linalg.norm(velocity)
        if speed > lim.v_max_mps:
            velocity *= lim.v_max_mps / speed
        self.position_m += 0.5 * (self.velocity_mps + velocity) * dt_s
        self.velocity_mps = velocity
        self._turn(dt_s)
        self._advance_mode()

    def _reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        times, points, velocities = self._times_s, self._points_m, self._velocities_mps
        if t_s >= times[-1]:
            return points[-1], np.zeros(3), np.zeros(3)
        i = int(np.clip(np.searchsorted(times, t_s, side="right") - 1, 0, len(times) - 2))
        w = (t_s - times[i]) / (times[i + 1] - times[i])
        position = (1 - w) * points[i] + w * points[i + 1]
        velocity = (1 - w) * velocities[i] + w * velocities[i + 1]
        acceleration = (velocities[i + 1] - velocities[i]) / (times[i + 1] - times[i])
        return position, velocity, acceleration

    def _turn(self, dt_s: float) -> None:
        step = self.limits.yaw_rate_radps * dt_s
        if self.mode is Mode.LOOKING_AROUND:
            turn = min(step, self._turn_left_rad)
            self.yaw_rad += turn
            self._turn_left_rad -= turn
            return
        horizontal = self.velocity_mps[:2]
        if np.linalg.norm(horizontal) > 0.05:  # face where it goes
            error = np.angle(np.exp(1j * (np.arctan2(horizontal[1], horizontal[0]) - self.yaw_rad)))
            self.yaw_rad += float(np.clip(error, -step, step))
        self.yaw_rad = float(np.angle(np.exp(1j * self.yaw_rad)))

    def _advance_mode(self) -> None:
        if self.mode is Mode.TRACKING and self._clock_s >= self._times_s[-1] and self.at_rest:
            if np.linalg.norm(self.position_m - self._points_m[-1]) <= END_TOLERANCE_M:  # not an overshoot's turn
                self.mode = Mode.IDLE
        elif self.mode is Mode.BRAKING and self.at_rest:
            self.velocity_mps[:] = 0.0
            if self._turn_left_rad > 0:
                self._begin_look_around()
            else:
                self.mode = Mode.IDLE
        elif self.mode is Mode.LOOKING_AROUND and self._turn_left_rad <= 0:
            if self._points_m is None or (self._clock_s >= self._times_s[-1] and self.at_rest):
                self._points_m = self._times_s = None
                self.mode = Mode.IDLE
